// SPDX-License-Identifier: GPL-3.0-or-later
// GP interpolation transitions (paper sec. 3.3): hand-computed cases, the blend weights, an independent 1-based
// reference implementation of the paper's formula, exact endpoints, and the adaptive length search (3.3.1).
#include <cmath>
#include <optional>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "synth/latent_model.h"
#include "synth/transition.h"
#include "portable_random.h"
#include "synthetic_tables.h"

namespace coverbal::synth {
namespace {

Eigen::VectorXd vec(std::initializer_list<double> v) {
  Eigen::VectorXd x(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double d : v) x(i++) = d;
  return x;
}

TransitionEnds ends_of(const Eigen::VectorXd& a, const Eigen::VectorXd& b, const Eigen::VectorXd& c,
                       const Eigen::VectorXd& d) {
  return TransitionEnds{a, b, c, d};
}

// M = 5, the smallest transition, constant-velocity predictors: by hand,
// forward[2] = 2 p1 - p0 = (2, 0), backward[2] = 2 p3 - p4 = (3, 1), path[2] = (2.5, 0.5) (weights 1/2, 1/2).
TEST(SynthTransition, SmallestLengthByHand) {
  const ConstantVelocityPredictor cv;
  const TransitionEnds e = ends_of(vec({0, 0}), vec({1, 0}), vec({4, 1}), vec({5, 1}));
  const TransitionPath t = interpolate_transition(e, 5, cv, cv);
  ASSERT_EQ(t.path.rows(), 5);
  EXPECT_DOUBLE_EQ(t.forward(2, 0), 2.0);
  EXPECT_DOUBLE_EQ(t.forward(2, 1), 0.0);
  EXPECT_DOUBLE_EQ(t.backward(2, 0), 3.0);
  EXPECT_DOUBLE_EQ(t.backward(2, 1), 1.0);
  EXPECT_DOUBLE_EQ(t.path(2, 0), 2.5);
  EXPECT_DOUBLE_EQ(t.path(2, 1), 0.5);
  // MSD by hand: steps (1,0), (1.5,0.5), (1.5,0.5), (1,0) -> (1 + 2.5 + 2.5 + 1) / 4 = 1.75.
  EXPECT_DOUBLE_EQ(t.mean_square_step, 1.75);
  // forward - backward at k = 2: (2, 0) - (3, 1) = (-1, -1), squared norm 2.
  EXPECT_DOUBLE_EQ(t.mean_square_disagreement, 2.0);
}

// M = 6 with asymmetric, different predictors, so argument order and "each direction on its own trajectory"
// matter. f(a, b) = a + 2b, g(a, b) = a - b; path = [1, 2, ?, ?, 3, 5] (1-D).
//   forward[2] = f(1, 2) = 5,   forward[3] = f(2, 5) = 12
//   backward[3] = g(5, 3) = 2,  backward[2] = g(3, 2) = 1
//   path[2] = (5*2 + 1*1)/3 = 11/3,   path[3] = (12*1 + 2*2)/3 = 16/3
TEST(SynthTransition, LengthSixByHandWithAsymmetricPredictors) {
  const FunctionPredictor f([](const Eigen::VectorXd& a, const Eigen::VectorXd& b) -> Eigen::VectorXd { return a + 2 * b; });
  const FunctionPredictor g([](const Eigen::VectorXd& a, const Eigen::VectorXd& b) -> Eigen::VectorXd { return a - b; });
  const TransitionPath t = interpolate_transition(ends_of(vec({1}), vec({2}), vec({3}), vec({5})), 6, f, g);
  EXPECT_DOUBLE_EQ(t.forward(2, 0), 5.0);
  EXPECT_DOUBLE_EQ(t.forward(3, 0), 12.0);
  EXPECT_DOUBLE_EQ(t.backward(3, 0), 2.0);
  EXPECT_DOUBLE_EQ(t.backward(2, 0), 1.0);
  EXPECT_NEAR(t.path(2, 0), 11.0 / 3.0, 1e-15);
  EXPECT_NEAR(t.path(3, 0), 16.0 / 3.0, 1e-15);
  const std::vector<double> expected{1, 2, 11.0 / 3.0, 16.0 / 3.0, 3, 5};
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(t.path(k, 0), expected[static_cast<std::size_t>(k)], 1e-15) << "k=" << k;
}

// Predictors returning constants A and B expose the weights: path[i] = A w_f(i) + B w_b(i). At the paper's
// i = 3 (k = 2) forward must weigh (M-4)/(M-3) and backward 1/(M-3); at i = M-2 the reverse.
TEST(SynthTransition, BlendWeightsMatchThePaper) {
  const FunctionPredictor fa([](const Eigen::VectorXd&, const Eigen::VectorXd&) -> Eigen::VectorXd { return vec({1, 0}); });
  const FunctionPredictor gb([](const Eigen::VectorXd&, const Eigen::VectorXd&) -> Eigen::VectorXd { return vec({0, 1}); });
  const Eigen::VectorXd z = vec({0, 0});
  for (int m = 5; m <= 12; ++m) {
    const TransitionPath t = interpolate_transition(ends_of(z, z, z, z), m, fa, gb);
    const double denom = m - 3;
    EXPECT_NEAR(t.path(2, 0), (m - 4) / denom, 1e-15) << "M=" << m << ": forward weight at i=3";
    EXPECT_NEAR(t.path(2, 1), 1 / denom, 1e-15) << "M=" << m << ": backward weight at i=3";
    EXPECT_NEAR(t.path(m - 3, 0), 1 / denom, 1e-15) << "M=" << m << ": forward weight at i=M-2";
    EXPECT_NEAR(t.path(m - 3, 1), (m - 4) / denom, 1e-15) << "M=" << m << ": backward weight at i=M-2";
    for (int k = 2; k <= m - 3; ++k) EXPECT_NEAR(t.path(k, 0) + t.path(k, 1), 1.0, 1e-15) << "weights sum to 1";
  }
}

// The paper's formula transcribed literally with 1-based arrays, as an independent reference.
Eigen::MatrixXd paper_reference(const TransitionEnds& e, int m, const LatentPredictor& f, const LatentPredictor& g) {
  const Eigen::Index q = e.first.size();
  std::vector<Eigen::VectorXd> fwd(static_cast<std::size_t>(m + 1)), bwd(static_cast<std::size_t>(m + 1)),
      path(static_cast<std::size_t>(m + 1));
  auto at = [](std::vector<Eigen::VectorXd>& v, int i) -> Eigen::VectorXd& { return v[static_cast<std::size_t>(i)]; };
  at(fwd, 1) = e.first;
  at(fwd, 2) = e.second;
  at(bwd, m - 1) = e.second_last;
  at(bwd, m) = e.last;
  for (int i = 3; i <= m - 2; ++i) at(fwd, i) = f.predict(at(fwd, i - 2), at(fwd, i - 1));
  for (int i = m - 2; i >= 3; --i) at(bwd, i) = g.predict(at(bwd, i + 2), at(bwd, i + 1));
  Eigen::MatrixXd out(m, q);
  out.row(0) = e.first.transpose();
  out.row(1) = e.second.transpose();
  out.row(m - 2) = e.second_last.transpose();
  out.row(m - 1) = e.last.transpose();
  for (int i = 3; i <= m - 2; ++i)
    out.row(i - 1) = ((at(fwd, i) * (m - 1 - i) + at(bwd, i) * (i - 2)) / (m - 3)).transpose();
  return out;
}

// Nonlinear, dimension-mixing dynamics (a damped rotation with a tanh), different forward and backward.
class MixingPredictor final : public LatentPredictor {
 public:
  MixingPredictor(double angle, double damping) : angle_(angle), damping_(damping) {}
  Eigen::VectorXd predict(const Eigen::VectorXd& a, const Eigen::VectorXd& b) const override {
    Eigen::VectorXd v = b - a;
    Eigen::VectorXd r = v;
    for (Eigen::Index d = 0; d + 1 < v.size(); d += 2) {
      r(d) = std::cos(angle_) * v(d) - std::sin(angle_) * v(d + 1);
      r(d + 1) = std::sin(angle_) * v(d) + std::cos(angle_) * v(d + 1);
    }
    return b + damping_ * r.array().tanh().matrix();
  }

 private:
  double angle_, damping_;
};

TEST(SynthTransition, MatchesLiteralOneBasedFormulaOnRandomCases) {
  std::mt19937_64 rng(7);
  coverbal::testing::normal_distribution<double> normal;
  const MixingPredictor f(0.3, 0.9), g(-0.2, 0.8);
  for (int trial = 0; trial < 200; ++trial) {
    const int q = 1 + trial % 5, m = 4 + trial % 20;
    auto rnd = [&] {
      Eigen::VectorXd x(q);
      for (int d = 0; d < q; ++d) x(d) = normal(rng);
      return x;
    };
    const TransitionEnds e{rnd(), rnd(), rnd(), rnd()};
    const TransitionPath t = interpolate_transition(e, m, f, g);
    const Eigen::MatrixXd ref = paper_reference(e, m, f, g);
    ASSERT_EQ(t.path.rows(), m);
    EXPECT_LE((t.path - ref).cwiseAbs().maxCoeff(), 1e-12) << "trial " << trial << " M=" << m << " Q=" << q;
    // Endpoints are exact (bitwise copies), whatever the predictors do.
    EXPECT_TRUE(t.path.row(0) == e.first.transpose());
    EXPECT_TRUE(t.path.row(1) == e.second.transpose());
    EXPECT_TRUE(t.path.row(m - 2) == e.second_last.transpose());
    EXPECT_TRUE(t.path.row(m - 1) == e.last.transpose());
  }
}

TEST(SynthTransition, LengthFourIsACutAndShorterIsMisuse) {
  const ConstantVelocityPredictor cv;
  const TransitionEnds e = ends_of(vec({0}), vec({1}), vec({7}), vec({8}));
  const TransitionPath t = interpolate_transition(e, 4, cv, cv);
  ASSERT_EQ(t.path.rows(), 4);
  EXPECT_EQ(t.path(1, 0), 1.0);
  EXPECT_EQ(t.path(2, 0), 7.0);
  EXPECT_THROW(interpolate_transition(e, 3, cv, cv), std::invalid_argument);
  const FunctionPredictor wrong([](const Eigen::VectorXd&, const Eigen::VectorXd&) -> Eigen::VectorXd { return vec({1, 2}); });
  EXPECT_THROW(interpolate_transition(e, 6, wrong, cv), std::invalid_argument);
}

// Static ends A (twice) and B (twice), constant velocity: forward stays at A, backward at B, the path is the
// linear blend; M-3 of the M-1 steps have length D/(M-3), so MSD = D^2 / ((M-3)(M-1)).
// Threshold 1: D^2 = 1 passes at M = 6 (1/15); D^2 = 100 needs (M-3)(M-1) >= 100, i.e. M = 14 on the 6, 8, ... grid.
TEST(SynthTransition, AdaptiveLengthGrowsWithDistance) {
  const ConstantVelocityPredictor cv;
  TransitionSearchParams p;
  p.start_length = 6;
  p.max_length = 30;
  p.length_step = 2;
  p.threshold = 1.0;
  const Eigen::VectorXd a = vec({0, 0});

  const TransitionSearchResult near = search_transition(ends_of(a, a, vec({1, 0}), vec({1, 0})), cv, cv, p);
  EXPECT_TRUE(near.accepted);
  EXPECT_EQ(near.length, 6) << "a nearby target is accepted at the start length";
  EXPECT_EQ(near.tries, 1);
  EXPECT_NEAR(near.path.mean_square_step, 1.0 / 15.0, 1e-14);

  const TransitionSearchResult far = search_transition(ends_of(a, a, vec({6, 8}), vec({6, 8})), cv, cv, p);
  EXPECT_TRUE(far.accepted);
  EXPECT_EQ(far.length, 14) << "a distant target needs a longer transition";
  EXPECT_EQ(far.tries, 5);
  EXPECT_NEAR(far.path.mean_square_step, 100.0 / (11.0 * 13.0), 1e-12);

  // Beyond the limit: (27)(29) = 783 < 1000, so nothing up to M = 30 is accepted; all 13 lengths were tried.
  const TransitionSearchResult unreachable =
      search_transition(ends_of(a, a, vec({0, std::sqrt(1000.0)}), vec({0, std::sqrt(1000.0)})), cv, cv, p);
  EXPECT_FALSE(unreachable.accepted);
  EXPECT_EQ(unreachable.tries, 13);
  EXPECT_EQ(unreachable.length, 30);
}

TEST(SynthTransition, SearchStopsAtFirstLengthThatDoesNotFit) {
  const ConstantVelocityPredictor cv;
  TransitionSearchParams p;
  p.threshold = 1e-9;  // never accepted
  std::vector<int> asked;
  const TransitionSearchResult r = search_transition(
      [&](int m) -> std::optional<TransitionEnds> {
        asked.push_back(m);
        if (m > 10) return std::nullopt;
        return ends_of(vec({0}), vec({0}), vec({5}), vec({5}));
      },
      cv, cv, p);
  EXPECT_FALSE(r.accepted);
  EXPECT_EQ(r.tries, 3);
  EXPECT_EQ(asked, (std::vector<int>{6, 8, 10, 12}));
  p.start_length = 4;
  EXPECT_THROW(p.check(), std::invalid_argument);
}

// ForwardRun: its rows are f run by hand from the two points; each is predicted once however often it is asked
// for; the same points keep them, other points start over.
TEST(SynthTransition, ForwardRunPredictsEachRowOnce) {
  const MixingPredictor mixing(0.4, 0.85);
  const CountingPredictor f(mixing);
  const Eigen::VectorXd p0 = vec({0.1, -0.3, 0.5}), p1 = vec({0.4, -0.1, 0.2});
  Eigen::MatrixXd by_hand(12, 3);
  Eigen::VectorXd a = p0, b = p1;
  for (int r = 0; r < 12; ++r) {
    by_hand.row(r) = mixing.predict(a, b).transpose();
    a = b;
    b = by_hand.row(r).transpose();
  }
  ForwardRun run(f);
  EXPECT_THROW(run.rows(1), std::logic_error);
  run.start(p0, p1);
  EXPECT_EQ(run.rows(0).rows(), 0);
  EXPECT_EQ(run.rows(0).cols(), 3);
  EXPECT_EQ(run.rows(5), by_hand.topRows(5));
  EXPECT_EQ(run.rows(3), by_hand.topRows(3));
  EXPECT_EQ(run.rows(12), by_hand);  // grown past its first capacity
  EXPECT_EQ(f.calls, 12);
  run.start(Eigen::VectorXd(p0), Eigen::VectorXd(p1));  // equal points: the rows are kept
  EXPECT_EQ(run.rows(12), by_hand);
  EXPECT_EQ(f.calls, 12);
  run.start(p1, p0);
  EXPECT_EQ(run.computed(), 0);
  EXPECT_EQ(run.rows(1).row(0), mixing.predict(p1, p0).transpose());
  EXPECT_EQ(f.calls, 13);
  EXPECT_EQ(run.predictions(), 13);
  EXPECT_THROW(run.start(vec({1}), vec({1, 2})), std::invalid_argument);
  EXPECT_EQ(roll_forward(p0, p1, 12, mixing), by_hand);
  EXPECT_EQ(roll_forward(p0, p1, 0, mixing).cols(), 3);  // [0][Q]
}

// A search whose left ends stay put (the stream's) runs f once for its longest length; every length's path is still
// interpolate_transition's for its ends, bit for bit, and a search whose left ends move (offline's) gives the same
// result through a shared run as through its own.
TEST(SynthTransition, SearchWithFixedLeftEndsPredictsForwardOnce) {
  const MixingPredictor mixing_f(0.3, 0.9), mixing_g(-0.2, 0.8);
  const CountingPredictor f(mixing_f), g(mixing_g);
  TransitionSearchParams p;
  p.threshold = 1e-9;  // never accepted: all 13 lengths, 6 .. 30
  const Eigen::VectorXd l0 = vec({0, 0.1}), l1 = vec({0.2, 0.1});
  auto right = [](int m) { return vec({3 + 0.1 * m, -1 + 0.05 * m}); };
  const EndsForLength fixed_left = [&](int m) -> std::optional<TransitionEnds> {
    return ends_of(l0, l1, right(m), right(m + 1));
  };
  const TransitionSearchResult r = search_transition(fixed_left, f, g, p);
  EXPECT_FALSE(r.accepted);
  EXPECT_EQ(r.tries, 13);
  EXPECT_EQ(f.calls, 26);   // the longest length's M - 4 rows (one run per length would make 182)
  EXPECT_EQ(g.calls, 182);  // the backward run starts at each length's own right ends
  const TransitionPath last = interpolate_transition(*fixed_left(30), 30, mixing_f, mixing_g);
  EXPECT_EQ(r.path.path, last.path);
  EXPECT_EQ(r.path.forward, last.forward);
  EXPECT_EQ(r.path.backward, last.backward);
  EXPECT_EQ(r.path.mean_square_step, last.mean_square_step);

  const EndsForLength moving_left = [&](int m) -> std::optional<TransitionEnds> {
    return ends_of(vec({-0.01 * m, 0.1}), l1, right(m), right(m + 1));
  };
  // Accepted at a middle length: the threshold is that length's own MSD (the shorter ones' are above it here).
  p.threshold = interpolate_transition(*moving_left(14), 14, mixing_f, mixing_g).mean_square_step;
  ASSERT_GT(interpolate_transition(*moving_left(6), 6, mixing_f, mixing_g).mean_square_step, p.threshold);
  ForwardRun shared(mixing_f);
  shared.start(l0, l1);
  shared.rows(30);
  const TransitionSearchResult own = search_transition(moving_left, mixing_f, mixing_g, p),
                               through_shared = search_transition(moving_left, shared, mixing_g, p);
  EXPECT_TRUE(own.accepted);
  EXPECT_GT(own.tries, 1);
  EXPECT_LE(own.length, 14);
  EXPECT_EQ(own.tries, through_shared.tries);
  EXPECT_EQ(own.accepted, through_shared.accepted);
  EXPECT_EQ(own.path.path, through_shared.path.path);
  EXPECT_EQ(own.path.path, interpolate_transition(*moving_left(own.length), own.length, mixing_f, mixing_g).path);
}

TEST(SynthTransition, RollForwardWithConstantVelocityIsALine) {
  const ConstantVelocityPredictor cv;
  const Eigen::MatrixXd r = roll_forward(vec({0, 1}), vec({1, 3}), 4, cv);
  ASSERT_EQ(r.rows(), 4);
  for (int t = 0; t < 4; ++t) {
    EXPECT_DOUBLE_EQ(r(t, 0), 2.0 + t);
    EXPECT_DOUBLE_EQ(r(t, 1), 5.0 + 2.0 * t);
  }
}

}  // namespace
}  // namespace coverbal::synth

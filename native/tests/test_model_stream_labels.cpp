// SPDX-License-Identifier: GPL-3.0-or-later
// The speech half as a stream (model/stream_labels.h LabelStream) with the bundled demo model on the bundled
// jfk.flac:
//   - its labels are those of the same steps run on whole arrays (causal feature rows, causal CRF inputs, the
//     observation window cut after the rows that arrived, fixed-lag decoding), for any push size, with and
//     without a gesture bias;
//   - every label is decided exactly when its latency says: no later than latency_seconds() after its frame's
//     time, and no more than one 10 ms analysis step earlier (the latency is neither broken nor overstated);
//   - a second utterance, bad options.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "audio/decode.h"
#include "audio/feature_stream.h"
#include "crf/fixed_lag.h"
#include "crf/model.h"
#include "model/coverbal_model.h"
#include "model/crf_input_stream.h"
#include "model/stream_labels.h"
#include "demo_data.h"
#include "test_support.h"

using coverbal::model::CoverbalModel;
using coverbal::testing::demo;
using coverbal::testing::jfk;
using coverbal::model::LabelStream;
using coverbal::model::StreamedLabel;
using coverbal::model::StreamLabelOptions;

namespace {

std::vector<StreamedLabel> run(const std::vector<float>& x, const StreamLabelOptions& o, size_t chunk,
                               std::vector<coverbal::audio::FeatureRow>* rows = nullptr) {
  LabelStream s(demo(), o);
  s.keep_rows(rows);
  std::vector<StreamedLabel> out;
  for (size_t i = 0; i < x.size(); i += chunk) s.push(x.data() + i, std::min(chunk, x.size() - i), out);
  s.finish(out);
  return out;
}

// The stream's chain: the model's, less o.switch_penalty on every change of label; and the fixed-lag decoder on whole
// arrays with it.
coverbal::crf::ChainWeights sticky(const coverbal::crf::ChainWeights& chain, const StreamLabelOptions& o) {
  coverbal::crf::ChainWeights c = chain;
  for (Eigen::Index i = 0; i < c.transition.rows(); ++i)
    for (Eigen::Index j = 0; j < c.transition.cols(); ++j) c.transition(i, j) -= i == j ? 0 : o.switch_penalty;
  return c;
}

std::vector<int> decode(const coverbal::crf::FrameMatrix& unary, const coverbal::crf::ChainWeights& chain,
                        const StreamLabelOptions& o) {
  coverbal::crf::FixedLagViterbi decoder(sticky(chain, o), o.crf_lag);
  std::vector<int> labels;
  int label = 0;
  for (Eigen::Index t = 0; t < unary.rows(); ++t)
    if (decoder.push(unary.row(t).data(), &label)) labels.push_back(label);
  decoder.finish(labels);
  return labels;
}

// The same steps on whole arrays: the rows' CRF inputs, their expansion, each frame's unary scores from the rows
// up to `wait` past it, then the fixed-lag decoder.
std::vector<int> on_arrays(const CoverbalModel& m, const std::vector<coverbal::audio::FeatureRow>& rows,
                           const StreamLabelOptions& o) {
  coverbal::model::CrfInputStream inputs(m.crf_input, static_cast<size_t>(std::round(o.input_window_s * m.fps)));
  Eigen::MatrixXd x(static_cast<Eigen::Index>(rows.size()), inputs.columns());
  std::vector<double> r(static_cast<size_t>(inputs.columns()));
  for (size_t t = 0; t < rows.size(); ++t) {
    inputs.push(rows[t], r.data());
    for (int c = 0; c < inputs.columns(); ++c) x(static_cast<Eigen::Index>(t), c) = r[static_cast<size_t>(c)];
  }
  const auto& obs = m.crf.observations;
  const Eigen::MatrixXd base = obs.expand(x);
  const long reach = std::max(0, obs.config().context - obs.config().lag);
  const long wait = o.observation_ahead < 0 ? reach : std::min<long>(reach, o.observation_ahead);
  const Eigen::Index T = x.rows();
  coverbal::crf::FrameMatrix unary(T, m.crf.num_labels());
  for (Eigen::Index t = 0; t < T; ++t) obs.unary_at(base, m.crf.state_weights, t, std::min<Eigen::Index>(T - 1, t + wait), unary.row(t).data());
  if (o.gesture_amount == 0) {
    coverbal::crf::FrameMatrix biased = unary;
    if (o.gesture_bias != 0) biased.rowwise() += o.gesture_bias * coverbal::crf::gesture_levels(m.crf.num_labels());
    return decode(biased, m.crf.chain, o);
  }
  // The running Gesture Amount by brute force: every second of frames (and at the first) the bias of the frames so
  // far (the window's worth), applied from that frame on.
  const Eigen::Index window = std::lround(o.gesture_window_s * m.fps), every = std::lround(m.fps);
  const Eigen::RowVectorXd g = coverbal::crf::gesture_levels(m.crf.num_labels());
  coverbal::crf::FrameMatrix shifted = unary;
  coverbal::crf::ChainInference inference;
  double b = 0;
  for (Eigen::Index t = 0; t < T; ++t) {
    if (t % every == 0) {
      const Eigen::Index first = std::max<Eigen::Index>(0, t - window + 1);
      b = coverbal::crf::gesture_bias_for(unary.middleRows(first, t - first + 1), o.gesture_amount, m.crf.chain,
                                          inference);
    }
    shifted.row(t) += b * g;
  }
  return decode(shifted, m.crf.chain, o);
}

std::vector<int> labels_of(const std::vector<StreamedLabel>& s) {
  std::vector<int> l;
  for (size_t i = 0; i < s.size(); ++i) {
    EXPECT_EQ(s[i].frame, static_cast<long>(i));
    l.push_back(s[i].label);
  }
  return l;
}

StreamLabelOptions low_latency() { return coverbal::model::stream_preset("low"); }

StreamLabelOptions whole_window() {
  StreamLabelOptions o;
  o.observation_ahead = -1;
  return o;
}

}  // namespace

TEST(ModelStreamLabels, TheStreamsLabelsAreTheArraysForAnyPushSize) {
  const double rate = demo().features.analysis_rate;
  const std::vector<float> x = jfk(rate);
  StreamLabelOptions biased;
  biased.gesture_bias = 0.5;
  for (const StreamLabelOptions& o : {StreamLabelOptions{}, low_latency(), whole_window(), biased}) {
    std::vector<coverbal::audio::FeatureRow> rows;
    const std::vector<int> reference = labels_of(run(x, o, 160, &rows));
    ASSERT_EQ(reference.size(), rows.size());
    EXPECT_EQ(reference, on_arrays(demo(), rows, o));
    for (size_t chunk : {size_t{1}, size_t{4096}, x.size()}) EXPECT_EQ(labels_of(run(x, o, chunk)), reference) << chunk;
  }
  // The bias moves labels towards gesture: the comparison can see a difference.
  EXPECT_NE(labels_of(run(x, biased, 160)), labels_of(run(x, StreamLabelOptions{}, 160)));
}

TEST(ModelStreamLabels, AGestureAmountIsARunningBiasOverTheSpeechSoFar) {
  const double rate = demo().features.analysis_rate;
  const std::vector<float> x = jfk(rate);
  auto share = [](const std::vector<int>& l) {
    return static_cast<double>(std::count_if(l.begin(), l.end(), [](int v) { return v > 0; })) / static_cast<double>(l.size());
  };
  std::vector<double> shares;
  for (double amount : {-0.6, 0.0, 0.6}) {
    StreamLabelOptions o;
    o.gesture_amount = amount;
    o.gesture_window_s = 4;  // shorter than jfk.flac's 11 s: the window slides
    std::vector<coverbal::audio::FeatureRow> rows;
    const std::vector<int> reference = labels_of(run(x, o, 160, &rows));
    EXPECT_EQ(reference, on_arrays(demo(), rows, o)) << amount;  // the brute-force schedule above
    for (size_t chunk : {size_t{1}, size_t{4096}}) EXPECT_EQ(labels_of(run(x, o, chunk)), reference) << chunk;
    shares.push_back(share(reference));
  }
  // Amount 0 is the model's own decision; the amount moves the share the way it says (0.000 / 0.776 / 1.000 when
  // measured on jfk.flac; offline generate with the same amounts: 0.0 / 0.733 / 1.0).
  EXPECT_EQ(shares[1], share(labels_of(run(x, StreamLabelOptions{}, 160))));
  EXPECT_LT(shares[0], shares[1] - 0.05);
  EXPECT_GT(shares[2], shares[1] + 0.05);
  std::printf("gesture share at amounts -0.6 / 0 / 0.6: %.3f / %.3f / %.3f\n", shares[0], shares[1], shares[2]);
  StreamLabelOptions both;
  both.gesture_amount = 0.5;
  both.gesture_bias = 1;
  EXPECT_THROW(LabelStream(demo(), both), std::invalid_argument);
  StreamLabelOptions out_of_range;
  out_of_range.gesture_amount = 2;
  EXPECT_THROW(LabelStream(demo(), out_of_range), std::invalid_argument);
}

TEST(ModelStreamLabels, EachLabelIsDecidedWhenItsLatencySays) {
  const double rate = demo().features.analysis_rate, fps = demo().fps;
  const std::vector<float> x = jfk(rate);
  const double hop = std::round(demo().features.hop_s * rate);
  for (const StreamLabelOptions& o : {StreamLabelOptions{}, low_latency(), whole_window()}) {
    LabelStream s(demo(), o);
    const double latency = s.latency_seconds();
    std::vector<StreamedLabel> out;
    for (size_t i = 0; i < x.size(); ++i) s.push(x.data() + i, 1, out);  // one sample at a time: exact stamps
    const size_t before_finish = out.size();
    s.finish(out);
    ASSERT_GT(before_finish, out.size() / 2);
    for (size_t i = 0; i < before_finish; ++i) {
      const double due = (static_cast<double>(out[i].frame) / fps + latency) * rate;
      ASSERT_LE(static_cast<double>(out[i].decided_at), std::ceil(due) + 1) << "frame " << out[i].frame << " late";
      ASSERT_GE(static_cast<double>(out[i].decided_at), due - hop - 1) << "frame " << out[i].frame << " latency overstated";
    }
    std::printf("latency %.3f s: %zu of %zu labels decided while the speech was arriving\n", latency, before_finish,
                out.size());
  }
}

TEST(ModelStreamLabels, ObservationWindowsBehindOrAheadOfTheFrame) {
  // The demo model centres its window on the frame (lag 0); with lag 5 it sees only the past, with -3 it reaches
  // 5 frames ahead: the base-row ring must hold every row each window reads (the same statistics and weights).
  const std::vector<float> x = jfk(demo().features.analysis_rate);
  for (int lag : {5, -3}) {
    CoverbalModel m = demo();
    auto config = m.crf.observations.config();
    config.lag = lag;
    const auto& o = m.crf.observations;
    m.crf.observations = coverbal::crf::ObservationMap::from_statistics(config, o.mean(), o.scale(), o.delta_mean(),
                                                                       o.delta_scale(), o.bin_edges());
    for (int ahead : {-1, 0, 2}) {
      StreamLabelOptions opt;
      opt.observation_ahead = ahead;
      LabelStream s(m, opt);
      std::vector<coverbal::audio::FeatureRow> rows;
      s.keep_rows(&rows);
      std::vector<StreamedLabel> out;
      for (size_t i = 0; i < x.size(); i += 160) s.push(x.data() + i, std::min<size_t>(160, x.size() - i), out);
      s.finish(out);
      EXPECT_EQ(labels_of(out), on_arrays(m, rows, opt)) << "lag " << lag << ", ahead " << ahead;
    }
  }
}

TEST(ModelStreamLabels, TheSwitchPenaltyKeepsTheDecoderFromExtraRuns) {
  // On jfk.flac the default preset's penalty takes out a label run the fixed-lag decoder gives without it (offline
  // Viterbi has 6 runs; the stream 9 without the penalty, 8 with it), at the same latency.
  const std::vector<float> x = jfk(demo().features.analysis_rate);
  auto runs = [](const std::vector<int>& l) {
    int n = l.empty() ? 0 : 1;
    for (size_t i = 1; i < l.size(); ++i) n += l[i] != l[i - 1];
    return n;
  };
  StreamLabelOptions plain = coverbal::model::stream_preset("default");
  ASSERT_GT(plain.switch_penalty, 0);
  const std::vector<int> sticky = labels_of(run(x, plain, 160));
  const double latency = coverbal::model::stream_label_latency(demo(), plain);
  plain.switch_penalty = 0;
  const std::vector<int> free = labels_of(run(x, plain, 160));
  EXPECT_LT(runs(sticky), runs(free));
  EXPECT_EQ(coverbal::model::stream_label_latency(demo(), plain), latency);
}

TEST(ModelStreamLabels, ThePresetsKeepTheirLatencyBudgets) {
  // The budgets for a live character: 400 ms by default, 250 ms at the lowest.
  ASSERT_EQ(std::string(coverbal::model::stream_presets().front().name), "default");
  EXPECT_LE(coverbal::model::stream_label_latency(demo(), coverbal::model::stream_preset("default")), 0.400);
  EXPECT_LE(coverbal::model::stream_label_latency(demo(), coverbal::model::stream_preset("low")), 0.250);
  EXPECT_LT(coverbal::model::stream_label_latency(demo(), coverbal::model::stream_preset("low")),
            coverbal::model::stream_label_latency(demo(), StreamLabelOptions{}));
  try {
    coverbal::model::stream_preset("fast");
    FAIL() << "an unknown preset was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("presets: default, low"), std::string::npos) << e.what();
  }
}

TEST(ModelStreamLabels, ASecondUtteranceAndBadOptions) {
  const std::vector<float> x = jfk(demo().features.analysis_rate);
  LabelStream s(demo(), StreamLabelOptions{});
  std::vector<StreamedLabel> first, second;
  for (std::vector<StreamedLabel>* out : {&first, &second}) {
    for (size_t i = 0; i < x.size(); i += 160) s.push(x.data() + i, std::min<size_t>(160, x.size() - i), *out);
    s.finish(*out);
  }
  ASSERT_EQ(first.size(), second.size());
  EXPECT_EQ(second.front().frame, 0);
  // The second utterance's frames and stamps count from its own start again: each label within its latency.
  const double rate = demo().features.analysis_rate;
  for (const StreamedLabel& l : second)
    ASSERT_LE(static_cast<double>(l.decided_at),
              std::ceil((static_cast<double>(l.frame) / demo().fps + s.latency_seconds()) * rate) + 160)
        << "frame " << l.frame;
  StreamLabelOptions bad;
  bad.crf_lag = -1;
  EXPECT_THROW(LabelStream(demo(), bad), std::invalid_argument);
  bad = StreamLabelOptions{};
  bad.observation_ahead = -2;
  EXPECT_THROW(LabelStream(demo(), bad), std::invalid_argument);
  bad = StreamLabelOptions{};
  bad.gesture_bias = std::nan("");
  EXPECT_THROW(LabelStream(demo(), bad), std::invalid_argument);
  bad = StreamLabelOptions{};
  bad.switch_penalty = -0.5;
  EXPECT_THROW(LabelStream(demo(), bad), std::invalid_argument);
  CoverbalModel motion_only = demo();
  motion_only.has_speech_model = false;
  EXPECT_THROW(LabelStream(motion_only, StreamLabelOptions{}), std::invalid_argument);
}

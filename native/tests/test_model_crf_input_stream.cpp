// SPDX-License-Identifier: GPL-3.0-or-later
// The streaming CRF inputs (model/crf_input_stream.h) against brute force: row t of the stream equals the last
// row of the offline input (model::crf_input_matrix) of the utterance cut after frame t, for every input kind,
// on the features of real speech (the bundled jfk.flac); the window forgets; bad arguments.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "audio/features.h"
#include "model/coverbal_model.h"
#include "model/crf_input_stream.h"
#include "test_support.h"

using coverbal::audio::FeatureRow;
using coverbal::audio::FeatureTrack;
using coverbal::model::CrfInput;
using coverbal::model::CrfInputStream;

namespace {

FeatureTrack jfk_features() {
  return coverbal::audio::compute_features_file(coverbal::testing::source_dir() + "/assets/speech/jfk.flac",
                                                coverbal::audio::FeatureConfig{});
}

FeatureRow row_of(const FeatureTrack& t, long k) {
  FeatureRow r;
  r.frame = k;
  for (int d = 0; d < FeatureTrack::kDims; ++d) r.values[static_cast<size_t>(d)] = t.values(k, d);
  r.speaking = t.speaking[static_cast<size_t>(k)] != 0;
  r.voiced = t.voiced[static_cast<size_t>(k)] != 0;
  r.f0_hz = t.f0_hz(k);
  r.loudness_db = t.loudness_db(k);
  return r;
}

// The track's first n frames, with its statistics and z-scores recomputed as offline does for an utterance.
FeatureTrack head(const FeatureTrack& t, long n) {
  FeatureTrack h = t;
  h.values = t.values.topRows(n);
  h.speaking.assign(t.speaking.begin(), t.speaking.begin() + n);
  h.voiced.assign(t.voiced.begin(), t.voiced.begin() + n);
  h.f0_hz = t.f0_hz.head(n);
  h.loudness_db = t.loudness_db.head(n);
  h.stats = coverbal::audio::compute_stats({&h});
  h.normalized = coverbal::audio::normalize(h, h.stats);
  return h;
}

}  // namespace

TEST(ModelCrfInputStream, EachRowIsTheOfflineInputOfTheUtteranceSoFar) {
  const FeatureTrack t = jfk_features();
  const long T = t.values.rows();
  ASSERT_GT(T, 100);
  for (CrfInput kind : {CrfInput::kRelativeAndSpeaking, CrfInput::kNormalized, CrfInput::kNormalizedAndSpeaking,
                        CrfInput::kValues, CrfInput::kValuesAndSpeaking}) {
    SCOPED_TRACE(coverbal::model::crf_input_name(kind));
    CrfInputStream stream(kind, static_cast<size_t>(T));
    std::vector<double> row(static_cast<size_t>(stream.columns()));
    double worst = 0;
    for (long k = 0; k < T; ++k) {
      stream.push(row_of(t, k), row.data());
      const Eigen::MatrixXd offline = coverbal::model::crf_input_matrix(head(t, k + 1), kind);
      ASSERT_EQ(offline.cols(), stream.columns());
      for (int c = 0; c < stream.columns(); ++c) worst = std::max(worst, std::abs(row[static_cast<size_t>(c)] - offline(k, c)));
    }
    // The same sums in the same order: exact for the medians, rounding only where a running sum is subtracted.
    EXPECT_LE(worst, 1e-9);
  }
}

TEST(ModelCrfInputStream, TheLastRowIsTheWholeUtterancesAndTheWindowForgets) {
  const FeatureTrack t = jfk_features();
  const long T = t.values.rows();
  const Eigen::MatrixXd offline = coverbal::model::crf_input_matrix(t, CrfInput::kRelativeAndSpeaking);
  CrfInputStream whole(CrfInput::kRelativeAndSpeaking, static_cast<size_t>(T));
  CrfInputStream short_window(CrfInput::kRelativeAndSpeaking, 10);
  std::vector<double> a(10), b(10);
  double differs = 0;
  for (long k = 0; k < T; ++k) {
    whole.push(row_of(t, k), a.data());
    short_window.push(row_of(t, k), b.data());
    if (t.speaking[static_cast<size_t>(k)]) differs += a[1] != b[1];
  }
  for (int c = 0; c < 10; ++c) EXPECT_EQ(a[static_cast<size_t>(c)], offline(T - 1, c)) << "column " << c;
  EXPECT_GT(differs, 0);  // a 10-frame window follows the speech's level, the whole-utterance one does not
}

TEST(ModelCrfInputStream, AShortWindowHoldsTheLastContributingFrames) {
  // Window of 12: the median f0 and energy are those of the last 12 voiced / speaking frames, the z-scores those
  // of the last 12 frames where each column is defined (brute force over the offline features' rows).
  const FeatureTrack t = jfk_features();
  const long T = t.values.rows();
  const size_t W = 12;
  CrfInputStream relative(CrfInput::kRelativeAndSpeaking, W), normalized(CrfInput::kNormalized, W);
  std::vector<double> a(10), b(9), f0s, energies;
  std::vector<std::vector<double>> defined(FeatureTrack::kDims);
  auto median_of_last = [&](const std::vector<double>& v) {
    std::vector<double> last(v.end() - static_cast<long>(std::min(W, v.size())), v.end());
    std::sort(last.begin(), last.end());
    return last[last.size() / 2];
  };
  double worst = 0;
  long dropped = 0;
  for (long k = 0; k < T; ++k) {
    const FeatureRow r = row_of(t, k);
    relative.push(r, a.data());
    normalized.push(r, b.data());
    if (r.speaking) {
      energies.push_back(r.values[FeatureTrack::kEnergy]);
      if (r.values[FeatureTrack::kF0] > 0) f0s.push_back(std::log2(r.values[FeatureTrack::kF0]));
      worst = std::max(worst, std::abs(a[FeatureTrack::kEnergy] - (r.values[FeatureTrack::kEnergy] - median_of_last(energies))));
      if (r.values[FeatureTrack::kF0] > 0)
        worst = std::max(worst, std::abs(a[FeatureTrack::kF0] -
                                         12.0 * (std::log2(r.values[FeatureTrack::kF0]) - median_of_last(f0s))));
    }
    for (int d = 0; d < FeatureTrack::kDims; ++d) {
      const bool def = r.speaking && ((d != FeatureTrack::kF0 && d != FeatureTrack::kNaq) || r.values[static_cast<size_t>(d)] != 0);
      if (!def) {
        EXPECT_EQ(b[static_cast<size_t>(d)], 0.0);
        continue;
      }
      auto& v = defined[static_cast<size_t>(d)];
      v.push_back(r.values[static_cast<size_t>(d)]);
      dropped += v.size() > W;
      const long n = static_cast<long>(std::min(W, v.size()));
      double mean = 0, var = 0;
      for (long i = 0; i < n; ++i) mean += v[v.size() - 1 - static_cast<size_t>(i)];
      mean /= static_cast<double>(n);
      for (long i = 0; i < n; ++i) var += std::pow(v[v.size() - 1 - static_cast<size_t>(i)] - mean, 2);
      const double sd = std::max(1e-9, std::sqrt(var / static_cast<double>(n)));
      worst = std::max(worst, std::abs(b[static_cast<size_t>(d)] - (r.values[static_cast<size_t>(d)] - mean) / sd));
    }
  }
  EXPECT_GT(dropped, 100);  // the window did drop values (so the running sums' removal ran)
  EXPECT_LE(worst, 1e-6);  // running sums against a fresh two-pass sum: rounding only
}

TEST(ModelCrfInputStream, BadArguments) {
  EXPECT_THROW(CrfInputStream(CrfInput::kRelativeAndSpeaking, 0), std::invalid_argument);
  EXPECT_EQ(CrfInputStream(CrfInput::kValues, 5).columns(), 9);
  EXPECT_EQ(CrfInputStream(CrfInput::kNormalizedAndSpeaking, 5).columns(), 10);
}

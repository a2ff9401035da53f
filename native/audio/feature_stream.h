// SPDX-License-Identifier: GPL-3.0-or-later
// The paper's 9-D feature rows of audio/features.h computed from a stream, with bounded lookahead: samples are
// pushed as they arrive and each motion frame's row comes out once it is final. Every step that needs the whole
// recording offline (audio/features.cpp) has a causal or bounded-lookahead form here:
//
//   step (offline)                          stream
//   pitch Viterbi over the recording        PitchTracker with lag pitch_lag analysis frames
//   silence reference: recording's max |x|  given (levels.peak_abs), or the largest frame peak so far
//   activity threshold from the file's      the same rule on given levels, or on the max and 10th percentile of
//     peak and 10th-percentile energy         the energy of the last level_window_s (RunningQuantile)
//   seeds, gap fill, hangover               the same rules on the frames up to activity_lag ahead; a seed beyond
//                                             that is not yet known (so a gap whose end is further is not filled)
//   tenseness calibration per utterance     given (FeatureConfig::use_given_calibration), or the median / MAD of
//                                             the last calibration_window_s of voiced speech, the fallback of
//                                             FeatureConfig::calibration until min_calibration_frames are held
//   NAQ after the pitch pass                per frame once its f0 is final and its window's samples arrived
//
// Oracle: with both lags covering the recording, levels and calibration given as the offline run found them,
// the rows equal compute_features' values, speaking and voiced exactly (native/tests/test_audio_feature_stream.cpp).
// The rows never depend on how the samples were cut into pushes: each decision sees exactly the frames its lag
// allows.
//
// Timing as in audio/features.h (analysis frame j centred on j * hop; motion frame k pools the analysis frames
// centred in [(k - 0.5) / fps, (k + 0.5) / fps)). Input: mono samples at FeatureConfig::analysis_rate (a stream at
// another rate is resampled before). No allocation per push once the buffers reached their size (the sample
// buffer grows only while the lookahead is still filling; std::vector capacity is kept across utterances).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "audio/features.h"
#include "audio/glottal.h"
#include "audio/pitch.h"
#include "audio/spectral.h"
#include "common/running_quantile.h"

namespace coverbal::audio {

// Levels a stream may be given instead of learning them as it goes (a studio's known microphone gain, or a test
// reproducing the offline run): <= 0 or NaN means "running".
struct StreamLevels {
  double peak_abs = 0;        // pitch's silence reference, max |x| (offline: the recording's)
  double energy_peak_db = 0;  // activity: peak frame energy in dB; used only when energy_given
  double energy_floor_db = 0; // activity: 10th-percentile frame energy in dB; used only when energy_given
  bool energy_given = false;
};

struct FeatureStreamConfig {
  long pitch_lag = 5;         // analysis frames (10 ms each) the pitch path waits before a frame's f0 is final
  long activity_lag = 15;     // analysis frames whose f0 is final after a frame's before its speaking flag is final
  // A pause whose end is not yet known is held as speech for up to this long after the last seed (offline fills
  // pauses of up to FeatureConfig::gap_fill_s once it sees the speech resume); 0 ends the speech at the pause
  // (the hangover still applies).
  double gap_hold_s = 0.3;
  double level_window_s = 60;        // running activity levels over this much audio
  double calibration_window_s = 60;  // running tenseness calibration over this much voiced speech
  StreamLevels levels;
};

// One motion frame's features, as the matching row of FeatureTrack.
struct FeatureRow {
  long frame = 0;  // motion frame index k (time k / fps)
  std::array<double, FeatureTrack::kDims> values{};  // physical units, all 0 where not speaking
  bool speaking = false, voiced = false;
  double f0_hz = 0;        // tracker f0, not gated by activity
  double loudness_db = 0;  // mean energy of the pooled analysis frames
  TensenessCalibration calibration;  // what the tenseness columns used
};

class FeatureStream {
 public:
  // Throws std::invalid_argument for a bad FeatureConfig (as compute_features) or negative lags / windows.
  FeatureStream(const FeatureConfig& config, const FeatureStreamConfig& stream);

  // Appends samples (mono, analysis rate) and the rows that became final to `out` (which is not cleared).
  // Throws InputError naming `source` for a NaN, infinite or out-of-range sample.
  void push(const float* samples, std::size_t n, std::vector<FeatureRow>& out, const char* source = "stream");
  // Ends the utterance: the last frames are final (zeros past the end, as offline), their rows appended; then
  // the stream is ready for the next utterance (running levels and calibration carry over, time restarts at 0).
  void finish(std::vector<FeatureRow>& out);

  // Samples past the centre of the last analysis frame motion frame k pools that must have arrived before row k
  // is final (the algorithmic latency of the features; the pooling window reaches about half a motion frame
  // past the frame's time).
  long lookahead_samples() const;
  double lookahead_seconds() const { return static_cast<double>(lookahead_samples()) / config_.analysis_rate; }
  // Motion frames that left so far in this utterance, and the samples pushed.
  long rows_emitted() const { return next_row_; }
  int64_t samples_pushed() const { return total_; }
  // The levels learned so far (the running ones; given ones are returned as given): a stream seeded with the
  // levels of an earlier one starts where that one ended.
  StreamLevels levels() const;

 private:
  // Per analysis frame, kept in rings of ring_ frames.
  struct Frame {
    float energy_db = 0, stationarity = 0, local_peak = 0;
    float block_max[kPeakSlopeBands] = {};
    float f0 = 0, peak_slope = 0, energy_slope = 0, naq = 0;
    bool naq_done = false;
    uint8_t speaking = 0;
  };
  Frame& at(long j) { return frames_[static_cast<std::size_t>(j % ring_)]; }
  const Frame& at(long j) const { return frames_[static_cast<std::size_t>(j % ring_)]; }
  const float* span(int64_t begin, int64_t end);  // samples [begin, end), zeros outside [0, total_)
  void advance(bool ending, std::vector<FeatureRow>& out);
  void analyse_frame(long j);
  void derive_frame(long d);
  bool glottal_frame(long d, bool ending);
  void decide_frame(long a);
  bool emit_row(long k, bool ending, std::vector<FeatureRow>& out);
  double activity_threshold() const;
  bool seed(long j, double threshold) const;
  void reset_utterance();

  FeatureConfig config_;
  FeatureStreamConfig stream_;
  int hop_;
  PitchAnalyzer pitch_;
  SpectralShapeAnalyzer shape_;
  PeakSlopeAnalyzer wavelets_;
  GlottalAnalyzer glottal_;
  PitchTracker tracker_;
  int64_t right_extent_;  // samples past a frame centre its analysis reads
  long ring_, reach_;  // frames held; how far before the oldest cursor decisions and rows read
  std::vector<Frame> frames_;
  std::vector<float> previous_bands_, bands_;
  // Samples [buffer_start_, buffer_start_ + buffer_.size()) of the utterance.
  std::vector<float> buffer_, scratch_;
  int64_t buffer_start_ = 0, total_ = 0;
  // Cursors: frames analysed (stage A), final f0 (tracker), derived (peak slope, energy slope), glottal done,
  // speaking decided; motion rows emitted.
  long analysed_ = 0, tracked_ = 0, derived_ = 0, naq_done_ = 0, decided_ = 0, next_row_ = 0;
  long horizon_ = 0;   // frames the decision being made may see
  long levelled_ = 0;  // frames whose energy the running levels took
  int64_t max_half_;   // the longest glottal half window, samples
  long total_frames_ = -1;  // known once ending
  double running_peak_ = 0;
  RunningQuantile energy_levels_;
  RunningQuantile log_naq_, peak_slopes_;
  TensenessCalibration calibration_;
  std::vector<float> finished_f0_;
};

}  // namespace coverbal::audio

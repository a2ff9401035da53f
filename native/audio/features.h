// SPDX-License-Identifier: GPL-3.0-or-later
// The paper's 9-D prosodic / voice-quality feature vector per motion frame (Chiu & Marsella 2014), speech
// activity, and the normalisation statistics. Definitions and references: docs/features.md.
//
// Timing. Analysis frames are centred on j * hop (hop = 10 ms). Motion frame k (k = 0..T-1) stands for time
// k / fps and pools the analysis frames centred in [(k - 0.5) / fps, (k + 0.5) / fps) (the nearest one when
// fps > 100). T = ceil(duration * fps - 1e-9), duration = source samples / source rate, so a motion
// capture of the same length at the same rate has exactly T frames.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "audio/decode.h"
#include "audio/glottal.h"
#include "audio/pitch.h"
#include "common/progress.h"

namespace coverbal::audio {

// Per-speaker calibration of the tenseness memberships: robust centre and scale of ln(NAQ) and peak slope
// over voiced speech (median and 1.4826 * MAD).
struct TensenessCalibration {
  double log_naq_median = std::log(0.1);  // fallback when an utterance has too few voiced cycles
  double log_naq_scale = 0.3;
  double peak_slope_median = -0.3;
  double peak_slope_scale = 0.1;
  long frames = 0;  // analysis frames it was estimated from (0: the fallback above)
};

struct FeatureConfig {
  double fps = 15;                 // motion frame rate of the output rows
  double analysis_rate = 16000;    // Hz, everything is resampled to this (>= 16000 for peak slope)
  double hop_s = 0.01;             // analysis frame step
  double cache_seconds = 600;      // keep up to this much decoded audio for the second pass (4 bytes/sample)
  PitchConfig pitch;               // f0 tracker (YIN candidates + Viterbi)
  GlottalConfig glottal;           // IAIF / GCI / NAQ
  double energy_window_s = 0.025;  // Hann window for energy and mel bands
  double energy_floor_db = -120;   // log RMS of digital silence is clamped here
  int slope_half_frames = 5;       // energy slope: regression over +- this many analysis frames (110 ms)
  int stationarity_bands = 24;     // mel bands, 100 Hz .. 7600 Hz
  // Speech activity: seeds are voiced frames louder than the threshold
  //   min(peak - activity_headroom_db, max(peak - activity_range_db, floor + activity_snr_db))
  // (peak / floor = max / 10th percentile of frame energy in dB) in runs of at least min_voiced_s; gaps up to gap_fill_s between
  // seeds are filled (unvoiced consonants, short pauses) and each region is extended by up to hangover_s on
  // both sides while the energy stays above that threshold.
  // Range 35 dB and gap fill 0.7 s were chosen by cross-validation of the speech model inside each ZEGGS training
  // take under noise, rooms and pitch shifts (docs/features.md "Speech activity"): a threshold set by the speech's
  // own level rather than the noise floor's keeps the flag where it was in noise down to about 15 dB SNR. Models
  // trained before (50 dB, 0.3 s) keep theirs (model::legacy_features).
  double activity_range_db = 35;
  double activity_snr_db = 10;
  double activity_headroom_db = 25;  // keeps recordings without pauses (floor close to peak) active
  double min_voiced_s = 0.05;
  double gap_fill_s = 0.7;
  double hangover_s = 0.15;
  // Tenseness: score s = (z(peak slope) - z(ln NAQ)) / 2 with the calibration below, memberships
  // m_c = exp(-(s - c)^2 / (2 width^2)) for c = -1 (lax), 0 (modal), +1 (tense), normalised to sum 1.
  double tenseness_width = 0.5;
  bool use_given_calibration = false;  // true: use `calibration` (e.g. a speaker's), false: fit per utterance
  TensenessCalibration calibration;
  long min_calibration_frames = 50;    // fewer voiced frames than this: keep the fallback calibration
  // Scale floors, so a monotonous utterance (a sustained vowel) does not turn tiny wobbles into extremes.
  double min_log_naq_scale = 0.05;
  double min_peak_slope_scale = 0.02;
};

// Mean and standard deviation of each column over the frames where it is defined (speaking; f0 and NAQ
// also voiced with a value), used for z-scoring.
struct FeatureStats {
  Eigen::VectorXd mean;   // [9]
  Eigen::VectorXd stddev; // [9], floored at 1e-9
  Eigen::VectorXd count;  // [9] frames used
};

struct FeatureTrack {
  static constexpr int kDims = 9;
  // Columns, in the paper's order.
  static const std::array<const char*, kDims> names;
  enum Column { kF0 = 0, kEnergy, kEnergySlope, kNaq, kPeakSlope, kStationarity, kTenseLow, kTenseMid, kTenseHigh };

  double fps = 0;
  double duration_s = 0;
  AudioInfo source;
  Eigen::MatrixXd values;        // [T][9] physical units (docs/features.md); all 0 where not speaking
  Eigen::MatrixXd normalized;    // [T][9] (values - mean) / stddev where defined, 0 elsewhere
  std::vector<uint8_t> speaking; // [T] speech activity (with hangover)
  std::vector<uint8_t> voiced;   // [T] majority of the pooled analysis frames voiced
  Eigen::VectorXd f0_hz;         // [T] tracker f0, 0 unvoiced; not gated by speech activity
  Eigen::VectorXd loudness_db;   // [T] energy_db averaged over the frame's analysis frames; not gated (for timing)
  FeatureStats stats;            // per-utterance statistics that produced `normalized`
  TensenessCalibration calibration;  // used for columns 6-8
  long analysis_frames = 0;
  long voiced_cycles = 0;        // glottal cycles that contributed to NAQ
};

// Throws std::invalid_argument naming the first setting out of range.
void check_feature_config(const FeatureConfig& config);

// Tenseness memberships of a frame (FeatureConfig: score s from peak slope and ln NAQ with the calibration,
// Gaussian memberships of width `width` at -1, 0, +1, normalised): out3 = {lax, modal, tense}.
void tenseness_memberships(double naq, double peak_slope, const TensenessCalibration& calibration, double width,
                           double* out3);

// Any file libsndfile reads. Throws InputError naming the file when it cannot be read or holds no samples.
FeatureTrack compute_features_file(const std::string& path, const FeatureConfig& config, const Progress& progress = {});
// samples: interleaved [n][channels] at `rate` Hz (n = frames per channel). Throws InputError naming `source`
// when n is 0 or a sample is NaN or infinite, std::invalid_argument for channels < 1 or a bad rate.
FeatureTrack compute_features_samples(const float* samples, size_t n, int channels, double rate,
                                      const FeatureConfig& config, const Progress& progress = {},
                                      const std::string& source = "samples");
FeatureTrack compute_features(SampleSource& source, const FeatureConfig& config, const Progress& progress = {});

// Statistics over several tracks (e.g. all of a speaker's takes) and z-scoring with them.
FeatureStats compute_stats(const std::vector<const FeatureTrack*>& tracks);
Eigen::MatrixXd normalize(const FeatureTrack& track, const FeatureStats& stats);

// Number of motion frames for a duration: ceil(duration * fps - 1e-9).
long motion_frame_count(double duration_s, double fps);

// Writes the track as CSV: time_s, the 9 columns, speaking, voiced, f0_hz (then '#'-comment lines with the
// statistics and calibration).
std::string features_csv(const FeatureTrack& track);

}  // namespace coverbal::audio

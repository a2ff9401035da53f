// SPDX-License-Identifier: GPL-3.0-or-later
// Fundamental frequency and voicing: YIN's cumulative mean normalised difference function (de Cheveigne &
// Kawahara 2002, JASA 111(4)) gives up to kMaxPitchCandidates period candidates per frame; a Viterbi path
// over candidates plus an "unvoiced" state, with Boersma's (1993) candidate strengths and transition costs
// (the ones Praat's "To Pitch (ac)" uses), picks f0 and the voicing decision for the whole recording, or, frame by
// frame with a fixed lag, for a stream (PitchTracker).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "audio/dsp.h"

namespace coverbal::audio {

struct PitchConfig {
  double min_hz = 60;                 // lowest f0 searched (sets the longest lag)
  double max_hz = 500;                // highest f0 searched
  double window_s = 0.025;            // YIN integration window W
  // voicing_threshold, silence_threshold and octave_cost were picked from a 12-point grid against Praat on
  // jfk.flac and the two ZEGGS takes (docs/features.md); the transition costs are Praat's defaults.
  double voicing_threshold = 0.5;     // Boersma's VoicingThreshold: strength (1 - d') a candidate must beat
  double silence_threshold = 0.05;    // frames whose peak is below this fraction of the global peak lean unvoiced
  double octave_cost = 0.02;          // per octave, favours the shorter period among near-equal dips
  double octave_jump_cost = 0.35;     // per octave of f0 change between consecutive 10 ms frames
  double voiced_unvoiced_cost = 0.14; // per voicing change (per 10 ms frame)
};

constexpr int kMaxPitchCandidates = 6;

// One analysis frame's candidates. strength = 1 - d'(tau) - octave cost, in (-inf, 1].
struct PitchFrame {
  float freq[kMaxPitchCandidates];
  float strength[kMaxPitchCandidates];
  uint8_t count = 0;
  float local_peak = 0;  // max |x| over the integration window
};

class PitchAnalyzer {
 public:
  PitchAnalyzer(const PitchConfig& config, double rate);
  // Samples analyze() needs, taken from frame_centre - segment_length()/2.
  int segment_length() const { return segment_length_; }
  void analyze(const float* segment, PitchFrame& out);

 private:
  PitchConfig config_;
  double rate_;
  int window_;         // W, samples
  int min_lag_, max_lag_;
  int segment_length_; // W + max_lag + 2
  RealFft fft_;
  std::vector<double> x_, y_, corr_, prefix_, cmndf_;
  std::vector<std::complex<double>> X_, Y_;
};

// The Viterbi path over candidates, frame by frame with a fixed lag (the pitch form of crf/fixed_lag.h). States:
// 0 = unvoiced, s >= 1 = candidate s - 1. With Boersma's strengths and costs (per 10 ms, scaled by 0.01 / hop_s):
//   local(t, 0) = vt + max(0, 2 - (local_peak_t / peak_t) / (silence_threshold / (1 + vt)))
//   local(t, s) = strength_t[s - 1]
//   cost(0, 0) = 0, cost(0, s) = cost(s, 0) = voiced_unvoiced_cost, cost(p, s) = octave_jump_cost |log2(f_p / f_s)|
//   score_t(s) = local(t, s) + max_p [score_{t-1}(p) - cost(p, s)],   back_t(s) = argmax_p (ties: lower p)
// Once frame t has arrived, frame t - lag is final: the best state at t followed back `lag` steps; finish()
// reads back the frames left. peak_t is the reference the silence term compares a frame's peak with: the
// recording's max |x| offline (track_pitch), a running or given level in a stream. With a lag covering the
// recording and one peak for all frames the path is track_pitch's, which is this tracker run to the end. Memory
// is fixed at construction ([lag + 2] frames of candidates and backpointers); push() allocates nothing.
class PitchTracker {
 public:
  // lag >= 0 frames; throws std::invalid_argument otherwise or for hop_s <= 0.
  PitchTracker(const PitchConfig& config, double hop_s, long lag);
  // Adds the next frame. Returns true and writes the f0 (Hz, 0 unvoiced) of the frame that became final.
  bool push(const PitchFrame& frame, double peak, float* f0);
  // Appends the f0 of the frames not yet final (oldest first) and resets for the next recording.
  void finish(std::vector<float>& out);
  void reset() { pushed_ = decided_ = 0; }
  long lag() const { return lag_; }

 private:
  static constexpr int kStates = kMaxPitchCandidates + 1;
  std::size_t slot(long long frame) const { return static_cast<std::size_t>(frame % ring_); }
  int best_state() const;
  float f0_of(long long frame, int state) const;

  PitchConfig config_;
  double vuc_, ojc_;
  long lag_;
  long long ring_;
  std::vector<PitchFrame> frames_;  // [ring]
  std::vector<uint8_t> back_;       // [ring][kStates]
  double score_[kStates];
  long long pushed_ = 0, decided_ = 0;
};

// Viterbi over all frames: f0 in Hz per frame, 0 where unvoiced. global_peak is max |x| of the recording;
// hop_s the frame step (costs are per 10 ms, as in Praat, and scaled by 0.01 / hop_s). A PitchTracker whose lag
// covers the recording.
std::vector<float> track_pitch(const std::vector<PitchFrame>& frames, double global_peak, const PitchConfig& config,
                               double hop_s);

}  // namespace coverbal::audio

// SPDX-License-Identifier: GPL-3.0-or-later
// Degraded copies of a recording, so that the speech model is trained on the conditions users record in
// (docs/features.md "Training on degraded copies"). Every function works on mono samples x: [n] at `rate` Hz and
// is deterministic for a given seed (own generator: the same copy on every platform and standard library).
//
//   noise   x + s * w, w coloured noise of unit power, s^2 = P_active(x) / 10^(snr/10): the SNR is measured on
//           active speech (20-ms frames within 40 dB of the loudest frame), as speech SNRs are quoted
//   room    x * h, h a synthetic impulse response: a unit direct path, then Gaussian noise under the
//           envelope 10^(-3 t / RT60) (energy falls 60 dB in RT60 seconds, Polack's statistical model) with
//           the tail's energy equal to the direct path's (0 dB direct-to-reverberant ratio); output truncated
//           to n samples and scaled back to the input's active power
//   band    4th-order Butterworth high-pass at low_hz and low-pass at high_hz (cascaded biquads)
//   gain    x * 10^(dB/20)
//   speed   x played `factor` times faster (band-limited resampling: tempo and pitch both scale, as a
//           shorter or longer vocal tract and a faster or slower speaker); round(n / factor) samples. Features
//           of the copy align with the clean frames when computed at fps * factor (Degradation::time_scale).
//   codec   x encoded and decoded in memory by libsndfile: MP3 (LAME) and Opus at a constant bit rate, Ogg
//           Vorbis (variable); the encoder setting is found by bisection on an excerpt of x so the stream has
//           the asked kbit/s (within the encoder's steps), and the decoded signal is re-aligned (the lag of
//           the best cross-correlation within 0.3 s) and cut or padded to n samples.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "audio/codec.h"
#include "audio/filters.h"

namespace coverbal::audio {

enum class NoiseColour { kWhite, kPink, kBrown };  // flat; -3 dB/octave; -6 dB/octave (above 20 Hz)

struct Degradation {
  enum class Kind { kNoise, kRoom, kBand, kGain, kSpeed, kCodec };
  Kind kind = Kind::kNoise;
  NoiseColour colour = NoiseColour::kWhite;  // noise only
  Codec codec = Codec::kMp3;                 // codec only
  // noise: SNR in dB; room: RT60 in s; band: lower edge in Hz; gain: dB; speed: factor (> 1 faster);
  // codec: kbit/s
  double value = 20;
  double high_hz = 0;  // band: upper edge in Hz

  // Text form, parsed back by parse(): "white:20", "pink:15", "brown:20", "room:0.5", "band:300-3400",
  // "telephone" (= band:300-3400), "gain:-12", "speed:1.1", "mp3:32", "ogg:48", "opus:24".
  std::string name() const;
  static Degradation parse(const std::string& text);  // throws std::invalid_argument quoting the text
  void check() const;                                 // throws std::invalid_argument on nonsensical values
  double time_scale() const { return kind == Kind::kSpeed ? value : 1.0; }
};

// Every kind of copy with its argument, for help texts: "white:SNR, pink:SNR, ..., opus:KBPS".
std::string degradation_kinds();

// Which degraded copies of every training take the speech model also learns from.
struct AugmentConfig {
  std::vector<Degradation> copies;  // empty: no augmentation
  uint64_t seed = 0;                // copy c of take i uses a seed derived from (seed, i, c)

  // The standard set (`--augment standard`): noise of three colours at two levels, two rooms, the telephone
  // band and two speeds. The levels differ from those scripts/crf_robust_cv.py chooses settings on and from those
  // scripts/evaluate_robustness.py reports, so neither scores a condition the training heard exactly.
  static AugmentConfig standard();
  // "none", "standard", or a comma-separated list of Degradation names (whitespace ignored).
  static AugmentConfig parse(const std::string& spec);  // throws std::invalid_argument quoting the bad item
  std::string spec() const;                             // "none" or the comma-separated names
  bool empty() const { return copies.empty(); }
  void check() const;
};

// The degraded copy of x (see the header comment). Throws std::invalid_argument on a bad rate or degradation.
std::vector<float> degrade(const std::vector<float>& x, double rate, const Degradation& d, uint64_t seed);

// Seed of copy `copy` of take `take` (a SplitMix64 mix, so neighbouring indices give unrelated streams).
uint64_t copy_seed(uint64_t seed, uint64_t take, uint64_t copy);

// ---- building blocks (exposed for the tests) ----
// Mean power of the 20-ms frames within 40 dB of the loudest one (0 for silence).
double active_speech_power(const float* x, size_t n, double rate);
// n samples of noise with mean power exactly 1 (over the n samples).
std::vector<float> coloured_noise(size_t n, double rate, NoiseColour colour, uint64_t seed);
// Synthetic room impulse response (see the header comment), 1.5 RT60 long.
std::vector<float> room_impulse_response(double rate, double rt60, uint64_t seed);
// RT60 of an impulse response from Schroeder's backward-integrated energy decay: a least-squares line
// through the decay between -5 and -25 dB, extrapolated to 60 dB (T20).
double reverberation_time(const std::vector<float>& h, double rate);

}  // namespace coverbal::audio

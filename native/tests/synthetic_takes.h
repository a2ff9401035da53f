// SPDX-License-Identifier: GPL-3.0-or-later
// Synthetic takes for tests that need files: a WAV of a harmonic "voice" speaking in known intervals, and a
// ZEGGS-like upper body whose right arm rises while the voice speaks. Nothing licensed; generated per test.
#pragma once

#include <sndfile.h>
#include <stdlib.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "motion/bvh.h"
#include "portable_random.h"

namespace coverbal::testing {

// A fresh temporary folder, removed with everything in it at the end of the scope.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    std::random_device rd;  // mkdtemp's contract, on every platform: a new folder no one else made
    for (int attempt = 0; attempt < 100 && path.empty(); ++attempt) {
      const auto p = std::filesystem::temp_directory_path() / ("coverbal_test_" + std::to_string(rd()));
      std::error_code ec;
      if (std::filesystem::create_directory(p, ec)) path = p;
    }
    if (path.empty()) throw std::runtime_error("cannot create a temporary folder");
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

// Speaking pattern: speech (and gesture) in [2, 4.5) s and [6.5, 9) s of a 10 s take.
inline bool speaking_at(double t) { return (t >= 2.0 && t < 4.5) || (t >= 6.5 && t < 9.0); }

inline void write_wav(const std::string& path, const std::vector<float>& x, int rate) {
  SF_INFO info{};
  info.samplerate = rate;
  info.channels = 1;
  info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
  SNDFILE* f = sf_open(path.c_str(), SFM_WRITE, &info);
  if (!f) throw std::runtime_error("cannot write " + path);
  sf_write_float(f, x.data(), static_cast<sf_count_t>(x.size()));
  sf_close(f);
}

// A voiced, pitch-varying harmonic "voice" while speaking, near-silence otherwise.
inline std::vector<float> synthetic_speech(double seconds, int rate, unsigned seed) {
  std::mt19937 rng(seed);
  coverbal::testing::normal_distribution<float> noise(0.f, 1e-4f);
  std::vector<float> x(static_cast<size_t>(seconds * rate));
  double phase = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    const double t = static_cast<double>(i) / rate;
    const double f0 = 140 + 30 * std::sin(2 * M_PI * 0.7 * t);
    phase += 2 * M_PI * f0 / rate;
    double v = 0;
    if (speaking_at(t)) {
      const double syll = 0.6 + 0.4 * std::sin(2 * M_PI * 4.0 * t);  // syllable-rate loudness
      for (int h = 1; h <= 12; ++h) v += std::sin(h * phase) / h;
      v *= 0.15 * syll;
    }
    x[i] = static_cast<float>(v) + noise(rng);
  }
  return x;
}

// ZEGGS-like upper body (Y up, cm): the right arm rises while speaking, with a beat; small idle sway.
inline motion::Motion synthetic_take(double seconds, double fps, double beat_phase) {
  const std::string hierarchy =
      "HIERARCHY\nROOT Hips\n{\n OFFSET 0 100 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
      " JOINT Spine\n {\n  OFFSET 0 20 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "  JOINT RightArm\n  {\n   OFFSET -18 25 0\n   CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "   JOINT RightForeArm\n   {\n    OFFSET 0 -28 0\n    CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "    JOINT RightHand\n    {\n     OFFSET 0 -25 0\n     CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "     End Site\n     {\n      OFFSET 0 -8 0\n     }\n    }\n   }\n  }\n"
      "  JOINT LeftArm\n  {\n   OFFSET 18 25 0\n   CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "   JOINT LeftForeArm\n   {\n    OFFSET 0 -28 0\n    CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "    JOINT LeftHand\n    {\n     OFFSET 0 -25 0\n     CHANNELS 3 Zrotation Yrotation Xrotation\n"
      "     End Site\n     {\n      OFFSET 0 -8 0\n     }\n    }\n   }\n  }\n }\n}\n";
  const int frames = static_cast<int>(seconds * fps);
  std::string text = hierarchy + "MOTION\nFrames: " + std::to_string(frames) + "\nFrame Time: " + std::to_string(1.0 / fps) + "\n";
  double raise = 0;  // smoothed 0..1
  for (int f = 0; f < frames; ++f) {
    const double t = f / fps;
    // Motion lags speech a little, as in real data.
    const double target = speaking_at(t - 0.15) ? 1.0 : 0.0;
    raise += (target - raise) * std::min(1.0, 6.0 / fps);
    const double beat = raise * 12 * std::sin(2 * M_PI * 2.0 * t + beat_phase);
    const double shoulder = -(75 * raise + beat);          // about Z: the arm swings out and up
    const double elbow = -(40 * raise + 0.5 * beat);
    const double sway = 2 * std::sin(2 * M_PI * 0.3 * t);
    char row[512];
    std::snprintf(row, sizeof row, "0 100 0 0 %.4f 0 %.4f 0 0 %.4f 0 0 %.4f 0 0 0 0 0 %.4f 0 0 0 0 0 0 0 0\n", sway, sway * 0.5,
                  shoulder, elbow, 5 + sway);
    text += row;
  }
  return motion::parse_bvh(text, "synthetic.bvh");
}

}  // namespace coverbal::testing

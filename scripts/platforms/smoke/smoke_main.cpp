// Prints what the smoke checks found for one sound file (default: a FLAC file it writes itself), as one JSON line.
//   smoke [AUDIO_FILE]
// SPDX-License-Identifier: GPL-3.0-or-later
#include "smoke_core.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>

int main(int argc, char** argv) {
  try {
    namespace fs = std::filesystem;
    fs::path path;
    if (argc > 1) {
      path = fs::u8path(argv[1]);
    } else {
      path = fs::temp_directory_path() / "coverbal-smoke-sine.flac";
      smoke::write_flac_sine(path.u8string(), 16000);
    }
    if (!fs::is_regular_file(path)) throw std::runtime_error("no file " + path.u8string());
    const smoke::Audio audio = smoke::read_audio(path.u8string());
    const std::vector<float> up = smoke::resample(audio.mono, 48000.0 / audio.rate);
    nlohmann::json out = {
        {"file", path.filename().u8string()},
        {"bytes", fs::file_size(path)},
        {"frames", audio.frames},
        {"rate", audio.rate},
        {"channels", audio.channels},
        {"major_format", audio.format & 0xFFFF0000},
        {"resampled_48k_frames", up.size()},
        {"energy_4_threads", smoke::energy(audio.mono, 4)},
        {"energy_1_thread", smoke::energy(audio.mono, 1)},
        {"dpotrf_vs_eigen_max_diff", smoke::cholesky_difference(8)},
        {"openblas_threads", smoke::blas_threads()},
    };
    std::cout << out.dump() << std::endl;
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "smoke: %s\n", e.what());
    return 1;
  }
}

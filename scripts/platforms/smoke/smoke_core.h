// The checks of the platform smoke project (see CMakeLists.txt).
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace smoke {

struct Audio {
  std::int64_t frames = 0;
  int rate = 0;
  int channels = 0;
  int format = 0;
  std::vector<float> mono;  // the channels' mean
};

// Reads a sound file with libsndfile (sf_open); throws std::runtime_error with sf_strerror's text.
Audio read_audio(const std::string& path);
// Writes a one-second 440 Hz sine as 16-bit FLAC at RATE with libsndfile.
void write_flac_sine(const std::string& path, int rate);
// Writes a one-second 440 Hz sine at RATE in libsndfile's FORMAT (SF_FORMAT_* major | subtype).
void write_sine(const std::string& path, int rate, int format);
// The one-second 440 Hz sine of amplitude 0.5 that write_sine writes.
std::vector<float> sine(int rate);
// Encodes MONO at RATE in FORMAT into memory with libsndfile's virtual I/O (sf_open_virtual, as the core's audio
// code does); throws std::runtime_error with sf_strerror's text.
std::vector<unsigned char> encode_in_memory(const std::vector<float>& mono, int rate, int format);
// Decodes a sound file held in memory with libsndfile's virtual I/O.
Audio decode_in_memory(const std::vector<unsigned char>& bytes);
// The correlation coefficient of A and B over their common length (at lag 0).
double correlation(const std::vector<float>& a, const std::vector<float>& b);
// Whether libsndfile takes FORMAT for writing (sf_format_check).
bool format_supported(int format, int rate);
// The major formats this libsndfile reads and writes (SFC_GET_FORMAT_MAJOR), as SF_FORMAT_* codes.
std::vector<int> major_formats();
// Resamples with libsamplerate (src_simple, SRC_SINC_FASTEST).
std::vector<float> resample(const std::vector<float>& in, double ratio);
// Cholesky factor of a symmetric positive definite matrix by OpenBLAS's dpotrf, compared with Eigen's LLT:
// returns the largest absolute difference of the lower factors.
double cholesky_difference(int n);
// Sum of squares of X, computed by THREADS std::threads.
double energy(const std::vector<float>& x, int threads);
// The OpenBLAS thread count (scipy_openblas_get_num_threads).
int blas_threads();

}  // namespace smoke

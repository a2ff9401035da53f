// SPDX-License-Identifier: GPL-3.0-or-later
#include "smoke_core.h"

#include <Eigen/Dense>
#include <samplerate.h>
#include <sndfile.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <thread>

// scipy-openblas32 prefixes every symbol with scipy_; Fortran passes the length of a CHARACTER argument last.
extern "C" {
void scipy_dpotrf_(const char* uplo, const int* n, double* a, const int* lda, int* info, std::size_t uplo_len);
int scipy_openblas_get_num_threads(void);
}

namespace smoke {

namespace {

// Reads all of FILE (opened with INFO) and closes it; WHAT names it in errors.
Audio read_all(SNDFILE* file, const SF_INFO& info, const std::string& what) {
  Audio audio;
  audio.frames = info.frames;
  audio.rate = info.samplerate;
  audio.channels = info.channels;
  audio.format = info.format;
  std::vector<float> interleaved(static_cast<std::size_t>(info.frames) * info.channels);
  const sf_count_t got = sf_readf_float(file, interleaved.data(), info.frames);
  sf_close(file);
  if (got != info.frames) throw std::runtime_error("sf_readf_float " + what + ": short read");
  audio.mono.resize(static_cast<std::size_t>(got));
  for (sf_count_t i = 0; i < got; ++i) {
    float sum = 0;
    for (int c = 0; c < info.channels; ++c) sum += interleaved[static_cast<std::size_t>(i * info.channels + c)];
    audio.mono[static_cast<std::size_t>(i)] = sum / static_cast<float>(info.channels);
  }
  return audio;
}

// A growable, seekable byte buffer behind SF_VIRTUAL_IO.
struct Memory {
  std::vector<unsigned char> bytes;
  sf_count_t position = 0;
};
Memory& memory(void* user) { return *static_cast<Memory*>(user); }
sf_count_t memory_length(void* user) { return static_cast<sf_count_t>(memory(user).bytes.size()); }
sf_count_t memory_seek(sf_count_t offset, int whence, void* user) {
  Memory& m = memory(user);
  const sf_count_t base = whence == SEEK_SET ? 0 : whence == SEEK_CUR ? m.position : memory_length(user);
  if (base + offset < 0) return -1;
  m.position = base + offset;
  return m.position;
}
sf_count_t memory_read(void* ptr, sf_count_t count, void* user) {
  Memory& m = memory(user);
  const sf_count_t n = std::max<sf_count_t>(0, std::min(count, memory_length(user) - m.position));
  if (n > 0) std::memcpy(ptr, m.bytes.data() + m.position, static_cast<std::size_t>(n));
  m.position += n;
  return n;
}
sf_count_t memory_write(const void* ptr, sf_count_t count, void* user) {
  Memory& m = memory(user);
  if (count <= 0) return 0;
  if (m.position + count > memory_length(user)) m.bytes.resize(static_cast<std::size_t>(m.position + count));
  std::memcpy(m.bytes.data() + m.position, ptr, static_cast<std::size_t>(count));
  m.position += count;
  return count;
}
sf_count_t memory_tell(void* user) { return memory(user).position; }
SF_VIRTUAL_IO memory_io() { return {memory_length, memory_seek, memory_read, memory_write, memory_tell}; }

}  // namespace

Audio read_audio(const std::string& path) {
  SF_INFO info{};
  SNDFILE* file = sf_open(path.c_str(), SFM_READ, &info);
  if (!file) throw std::runtime_error("sf_open " + path + ": " + sf_strerror(nullptr));
  return read_all(file, info, path);
}

std::vector<unsigned char> encode_in_memory(const std::vector<float>& mono, int rate, int format) {
  SF_VIRTUAL_IO io = memory_io();
  Memory m;
  SF_INFO info{};
  info.samplerate = rate;
  info.channels = 1;
  info.format = format;
  SNDFILE* file = sf_open_virtual(&io, SFM_WRITE, &info, &m);
  if (!file) throw std::runtime_error(std::string("sf_open_virtual (write): ") + sf_strerror(nullptr));
  const auto frames = static_cast<sf_count_t>(mono.size());
  const sf_count_t wrote = sf_writef_float(file, mono.data(), frames);
  const std::string error = sf_strerror(file);
  if (int err = sf_close(file)) throw std::runtime_error(std::string("sf_close (virtual): ") + sf_error_number(err));
  if (wrote != frames) throw std::runtime_error("sf_writef_float (virtual): short write: " + error);
  return m.bytes;
}

Audio decode_in_memory(const std::vector<unsigned char>& bytes) {
  SF_VIRTUAL_IO io = memory_io();
  Memory m;
  m.bytes = bytes;
  SF_INFO info{};
  SNDFILE* file = sf_open_virtual(&io, SFM_READ, &info, &m);
  if (!file) throw std::runtime_error(std::string("sf_open_virtual (read): ") + sf_strerror(nullptr));
  return read_all(file, info, "(virtual)");
}

double correlation(const std::vector<float>& a, const std::vector<float>& b) {
  const std::size_t n = std::min(a.size(), b.size());
  if (n == 0) return 0.0;
  double mean_a = 0, mean_b = 0;
  for (std::size_t i = 0; i < n; ++i) {
    mean_a += a[i];
    mean_b += b[i];
  }
  mean_a /= static_cast<double>(n);
  mean_b /= static_cast<double>(n);
  double ab = 0, aa = 0, bb = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = a[i] - mean_a, y = b[i] - mean_b;
    ab += x * y;
    aa += x * x;
    bb += y * y;
  }
  return aa > 0 && bb > 0 ? ab / std::sqrt(aa * bb) : 0.0;
}

void write_flac_sine(const std::string& path, int rate) { write_sine(path, rate, SF_FORMAT_FLAC | SF_FORMAT_PCM_16); }

bool format_supported(int format, int rate) {
  SF_INFO info{};
  info.samplerate = rate;
  info.channels = 1;
  info.format = format;
  return sf_format_check(&info) != 0;
}

std::vector<int> major_formats() {
  int count = 0;
  sf_command(nullptr, SFC_GET_FORMAT_MAJOR_COUNT, &count, sizeof count);
  std::vector<int> out;
  for (int i = 0; i < count; ++i) {
    SF_FORMAT_INFO info{};
    info.format = i;
    if (sf_command(nullptr, SFC_GET_FORMAT_MAJOR, &info, sizeof info) == 0) out.push_back(info.format);
  }
  return out;
}

void write_sine(const std::string& path, int rate, int format) {
  SF_INFO info{};
  info.samplerate = rate;
  info.channels = 1;
  info.format = format;
  SNDFILE* file = sf_open(path.c_str(), SFM_WRITE, &info);
  if (!file) throw std::runtime_error("sf_open (write) " + path + ": " + sf_strerror(nullptr));
  const std::vector<float> tone = sine(rate);
  const sf_count_t wrote = sf_writef_float(file, tone.data(), rate);
  sf_close(file);
  if (wrote != rate) throw std::runtime_error("sf_writef_float " + path + ": short write");
}

std::vector<float> sine(int rate) {
  std::vector<float> tone(static_cast<std::size_t>(rate));
  for (std::size_t i = 0; i < tone.size(); ++i)
    tone[i] = 0.5f * static_cast<float>(std::sin(2 * 3.14159265358979 * 440.0 * static_cast<double>(i) / rate));
  return tone;
}

std::vector<float> resample(const std::vector<float>& in, double ratio) {
  std::vector<float> out(static_cast<std::size_t>(std::ceil(static_cast<double>(in.size()) * ratio)) + 16);
  SRC_DATA data{};
  data.data_in = in.data();
  data.input_frames = static_cast<long>(in.size());
  data.data_out = out.data();
  data.output_frames = static_cast<long>(out.size());
  data.src_ratio = ratio;
  if (int err = src_simple(&data, SRC_SINC_FASTEST, 1)) throw std::runtime_error(src_strerror(err));
  out.resize(static_cast<std::size_t>(data.output_frames_gen));
  return out;
}

double cholesky_difference(int n) {
  Eigen::MatrixXd m = Eigen::MatrixXd::Random(n, n);
  Eigen::MatrixXd a = m.transpose() * m + n * Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd factor = a;  // column-major, as LAPACK wants
  int info = -1;
  scipy_dpotrf_("L", &n, factor.data(), &n, &info, 1);
  if (info != 0) throw std::runtime_error("dpotrf info " + std::to_string(info));
  Eigen::MatrixXd lower = factor.triangularView<Eigen::Lower>();
  Eigen::MatrixXd eigen_lower = a.llt().matrixL();
  return (lower - eigen_lower).cwiseAbs().maxCoeff();
}

double energy(const std::vector<float>& x, int threads) {
  std::vector<double> part(static_cast<std::size_t>(threads), 0.0);
  std::vector<std::thread> pool;
  const std::size_t chunk = (x.size() + threads - 1) / threads;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      const std::size_t begin = std::min(x.size(), chunk * t), end = std::min(x.size(), begin + chunk);
      for (std::size_t i = begin; i < end; ++i) part[static_cast<std::size_t>(t)] += double(x[i]) * x[i];
    });
  }
  for (auto& thread : pool) thread.join();
  double sum = 0;
  for (double p : part) sum += p;
  return sum;
}

int blas_threads() { return scipy_openblas_get_num_threads(); }

}  // namespace smoke

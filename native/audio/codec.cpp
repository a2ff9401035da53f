// SPDX-License-Identifier: GPL-3.0-or-later
#include "audio/codec.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

#include <sndfile.h>

namespace coverbal::audio {
namespace {
void check_rate(double rate) {
  if (!(rate > 0) || !std::isfinite(rate)) throw std::invalid_argument("degrade: sample rate must be positive");
}
}  // namespace

namespace {

struct MemoryFile {
  std::string bytes;
  sf_count_t position = 0;
};

sf_count_t vio_length(void* user) { return static_cast<sf_count_t>(static_cast<MemoryFile*>(user)->bytes.size()); }
sf_count_t vio_seek(sf_count_t offset, int whence, void* user) {
  auto* m = static_cast<MemoryFile*>(user);
  const sf_count_t base = whence == SEEK_SET ? 0 : whence == SEEK_CUR ? m->position : static_cast<sf_count_t>(m->bytes.size());
  m->position = std::max<sf_count_t>(0, base + offset);
  return m->position;
}
sf_count_t vio_read(void* out, sf_count_t count, void* user) {
  auto* m = static_cast<MemoryFile*>(user);
  const sf_count_t size = static_cast<sf_count_t>(m->bytes.size());
  const sf_count_t n = std::max<sf_count_t>(0, std::min(count, size - m->position));
  std::copy_n(m->bytes.data() + m->position, n, static_cast<char*>(out));
  m->position += n;
  return n;
}
sf_count_t vio_write(const void* in, sf_count_t count, void* user) {
  auto* m = static_cast<MemoryFile*>(user);
  const size_t end = static_cast<size_t>(m->position + count);
  if (m->bytes.size() < end) m->bytes.resize(end);
  std::copy_n(static_cast<const char*>(in), count, m->bytes.data() + m->position);
  m->position += count;
  return count;
}
sf_count_t vio_tell(void* user) { return static_cast<MemoryFile*>(user)->position; }

const char* codec_name(Codec c) { return c == Codec::kMp3 ? "MP3" : c == Codec::kOgg ? "Ogg Vorbis" : "Opus"; }

int codec_format(Codec c) {
  switch (c) {
    case Codec::kMp3: return SF_FORMAT_MPEG | SF_FORMAT_MPEG_LAYER_III;
    case Codec::kOgg: return SF_FORMAT_OGG | SF_FORMAT_VORBIS;
    case Codec::kOpus: return SF_FORMAT_OGG | SF_FORMAT_OPUS;
  }
  return 0;
}

// Encodes x at libsndfile's compression level (0 = best, 1 = smallest) and returns the stream.
std::string encode(const std::vector<float>& x, double rate, Codec codec, double level) {
  SF_VIRTUAL_IO io{vio_length, vio_seek, vio_read, vio_write, vio_tell};
  MemoryFile file;
  SF_INFO info{};
  info.samplerate = static_cast<int>(std::lround(rate));
  info.channels = 1;
  info.format = codec_format(codec);
  SNDFILE* f = sf_open_virtual(&io, SFM_WRITE, &info, &file);
  if (!f)
    throw std::runtime_error(std::string("augment: this libsndfile cannot encode ") + codec_name(codec) + " at " +
                             std::to_string(info.samplerate) + " Hz (" + sf_strerror(nullptr) + ")");
  if (codec != Codec::kOgg) {
    int mode = SF_BITRATE_MODE_CONSTANT;
    sf_command(f, SFC_SET_BITRATE_MODE, &mode, sizeof mode);
  }
  sf_command(f, SFC_SET_COMPRESSION_LEVEL, &level, sizeof level);
  const sf_count_t written = sf_write_float(f, x.data(), static_cast<sf_count_t>(x.size()));
  const int closed = sf_close(f);
  if (written != static_cast<sf_count_t>(x.size()) || closed != 0)
    throw std::runtime_error(std::string("augment: ") + codec_name(codec) + " encoding failed");
  return file.bytes;
}

std::vector<float> decode(const std::string& bytes, Codec codec) {
  SF_VIRTUAL_IO io{vio_length, vio_seek, vio_read, vio_write, vio_tell};
  MemoryFile file{bytes, 0};
  SF_INFO info{};
  SNDFILE* f = sf_open_virtual(&io, SFM_READ, &info, &file);
  if (!f) throw std::runtime_error(std::string("augment: cannot decode the ") + codec_name(codec) + " stream it made");
  std::vector<float> out;
  std::vector<float> block(static_cast<size_t>(4096 * std::max(1, info.channels)));
  for (sf_count_t n; (n = sf_readf_float(f, block.data(), 4096)) > 0;)
    for (sf_count_t i = 0; i < n; ++i) out.push_back(block[static_cast<size_t>(i * info.channels)]);
  sf_close(f);
  return out;
}

// The lag L in [0, max_lag] maximising sum_t x[t] y[t + L] over t in [from, from + span).
size_t best_lag(const std::vector<float>& x, const std::vector<float>& y, size_t max_lag, size_t from, size_t span) {
  size_t best = 0;
  double best_value = -1e300;
  const size_t end = std::min(x.size(), from + span);
  for (size_t lag = 0; lag <= max_lag; ++lag) {
    double s = 0;
    for (size_t t = from; t < end && t + lag < y.size(); ++t) s += static_cast<double>(x[t]) * y[t + lag];
    if (s > best_value) {
      best_value = s;
      best = lag;
    }
  }
  return best;
}

}  // namespace

CodecRoundTrip codec_round_trip(const std::vector<float>& x, double rate, Codec codec, double kbps) {
  check_rate(rate);
  CodecRoundTrip out;
  if (x.empty()) return out;
  // Bisection of the level on an excerpt (up to 4 s from the middle): the bit rate falls as the level grows.
  const size_t excerpt_n = std::min(x.size(), static_cast<size_t>(4 * rate));
  const size_t from = (x.size() - excerpt_n) / 2;
  const std::vector<float> excerpt(x.begin() + static_cast<std::ptrdiff_t>(from),
                                   x.begin() + static_cast<std::ptrdiff_t>(from + excerpt_n));
  auto rate_at = [&](double level) {
    return 8.0 * static_cast<double>(encode(excerpt, rate, codec, level).size()) / (excerpt_n / rate) / 1000.0;
  };
  double lo = 0.0, hi = 1.0, rate_lo = rate_at(lo), rate_hi = rate_at(hi);
  for (int i = 0; i < 6; ++i) {
    const double mid = 0.5 * (lo + hi), r = rate_at(mid);
    if (r > kbps) {
      lo = mid;
      rate_lo = r;
    } else {
      hi = mid;
      rate_hi = r;
    }
  }
  const double level = std::abs(rate_lo - kbps) <= std::abs(rate_hi - kbps) ? lo : hi;
  const std::string stream = encode(x, rate, codec, level);
  out.kbps = 8.0 * static_cast<double>(stream.size()) / (static_cast<double>(x.size()) / rate) / 1000.0;
  const std::vector<float> y = decode(stream, codec);
  const size_t lag = best_lag(x, y, static_cast<size_t>(0.3 * rate), from, std::min(excerpt_n, static_cast<size_t>(2 * rate)));
  out.samples.assign(x.size(), 0.0f);
  for (size_t t = 0; t < x.size() && t + lag < y.size(); ++t) out.samples[t] = y[t + lag];
  return out;
}

}  // namespace coverbal::audio

// SPDX-License-Identifier: GPL-3.0-or-later
#include "audio/augment.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include <samplerate.h>
#include <sndfile.h>

#include "audio/dsp.h"

namespace coverbal::audio {
namespace {

constexpr double kPi = 3.14159265358979323846;

uint64_t splitmix64(uint64_t& state) {
  uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// xoshiro256** (Blackman & Vigna) with Box-Muller normals: the same stream on every platform.
class Gaussian {
 public:
  explicit Gaussian(uint64_t seed) {
    for (auto& s : s_) s = splitmix64(seed);
  }
  double operator()() {
    if (have_spare_) {
      have_spare_ = false;
      return spare_;
    }
    double u1;
    do u1 = uniform(); while (u1 <= 0.0);
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2 * kPi * u2);
    have_spare_ = true;
    return r * std::cos(2 * kPi * u2);
  }

 private:
  static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  double uniform() {  // [0, 1) with 53 random bits
    const uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return static_cast<double>(result >> 11) * 0x1.0p-53;
  }
  uint64_t s_[4];
  double spare_ = 0;
  bool have_spare_ = false;
};

void check_rate(double rate) {
  if (!(rate > 0) || !std::isfinite(rate)) throw std::invalid_argument("degrade: sample rate must be positive");
}

// A biquad section (direct form I), coefficients normalised by a0.
struct Biquad {
  double b0, b1, b2, a1, a2;
  void run(std::vector<double>& x) const {
    double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
    for (double& v : x) {
      const double y = b0 * v + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
      x2 = x1;
      x1 = v;
      y2 = y1;
      y1 = y;
      v = y;
    }
  }
};

// Butterworth sections of 4th order: two biquads with Q = 1 / (2 cos(pi/8)), 1 / (2 cos(3 pi/8)) (bilinear,
// prewarped at the edge frequency).
std::vector<Biquad> butterworth4(double f, double rate, bool high_pass) {
  std::vector<Biquad> out;
  const double w0 = 2 * kPi * f / rate, c = std::cos(w0), s = std::sin(w0);
  for (double q : {1 / (2 * std::cos(kPi / 8)), 1 / (2 * std::cos(3 * kPi / 8))}) {
    const double alpha = s / (2 * q), a0 = 1 + alpha;
    const double b0 = high_pass ? (1 + c) / 2 : (1 - c) / 2;
    const double b1 = high_pass ? -(1 + c) : 1 - c;
    out.push_back({b0 / a0, b1 / a0, b0 / a0, -2 * c / a0, (1 - alpha) / a0});
  }
  return out;
}

// First-order shelf section from an analog pole/zero pair (rad/s) by the prewarped bilinear transform.
struct FirstOrder {
  double b0, b1, a1;
  FirstOrder(double pole_hz, double zero_hz, double rate) {
    const double k = 2 * rate;
    const double wp = k * std::tan(kPi * pole_hz / rate), wz = k * std::tan(kPi * zero_hz / rate);
    b0 = (k + wz) / (k + wp);
    b1 = (wz - k) / (k + wp);
    a1 = (wp - k) / (k + wp);
  }
};

std::vector<float> scaled(std::vector<double> v, double target_power) {
  double s = 0;
  for (double d : v) s += d * d;
  const double p = v.empty() ? 0.0 : s / static_cast<double>(v.size());
  const double g = p > 0 ? std::sqrt(target_power / p) : 0.0;
  std::vector<float> out(v.size());
  for (size_t i = 0; i < v.size(); ++i) out[i] = static_cast<float>(v[i] * g);
  return out;
}

std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

double parse_number(const std::string& text, const std::string& whole) {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (text.empty() || used != text.size() || !std::isfinite(v))
    throw std::invalid_argument("augment: '" + whole + "': '" + text + "' is not a number");
  return v;
}

std::string trimmed(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------
// Degradation and AugmentConfig

namespace {

// Every kind of copy once: its name, what it sets, its argument and the range check() allows (band: see check()).
struct KindEntry {
  const char* name;
  Degradation::Kind kind;
  NoiseColour colour;
  Codec codec;
  const char* argument;  // as the help shows it
  double low, high;      // allowed values
  const char* range;     // check()'s message
};
constexpr KindEntry kKinds[] = {
    {"white", Degradation::Kind::kNoise, NoiseColour::kWhite, Codec::kMp3, "SNR", -20, 80, "SNR must be within -20..80 dB"},
    {"pink", Degradation::Kind::kNoise, NoiseColour::kPink, Codec::kMp3, "SNR", -20, 80, "SNR must be within -20..80 dB"},
    {"brown", Degradation::Kind::kNoise, NoiseColour::kBrown, Codec::kMp3, "SNR", -20, 80, "SNR must be within -20..80 dB"},
    {"room", Degradation::Kind::kRoom, NoiseColour::kWhite, Codec::kMp3, "RT60", 0.05, 3, "RT60 must be within 0.05..3 s"},
    {"band", Degradation::Kind::kBand, NoiseColour::kWhite, Codec::kMp3, "LOW-HIGH", 0, 0, "band edges must satisfy 0 < low < high"},
    {"gain", Degradation::Kind::kGain, NoiseColour::kWhite, Codec::kMp3, "DB", -60, 40, "gain must be within -60..40 dB"},
    {"speed", Degradation::Kind::kSpeed, NoiseColour::kWhite, Codec::kMp3, "FACTOR", 0.5, 2, "speed factor must be within 0.5..2"},
    {"mp3", Degradation::Kind::kCodec, NoiseColour::kWhite, Codec::kMp3, "KBPS", 8, 320, "bit rate must be within 8..320 kbit/s"},
    {"ogg", Degradation::Kind::kCodec, NoiseColour::kWhite, Codec::kOgg, "KBPS", 8, 320, "bit rate must be within 8..320 kbit/s"},
    {"opus", Degradation::Kind::kCodec, NoiseColour::kWhite, Codec::kOpus, "KBPS", 8, 320, "bit rate must be within 8..320 kbit/s"},
};

const KindEntry& entry_of(const Degradation& d) {
  for (const KindEntry& k : kKinds)
    if (k.kind == d.kind && (k.kind != Degradation::Kind::kNoise || k.colour == d.colour) &&
        (k.kind != Degradation::Kind::kCodec || k.codec == d.codec))
      return k;
  throw std::invalid_argument("augment: bad degradation kind");
}

}  // namespace

std::string degradation_kinds() {
  std::string out;
  for (const KindEntry& k : kKinds) {
    out += (out.empty() ? "" : ", ") + std::string(k.name) + ":" + k.argument;
    if (k.kind == Degradation::Kind::kBand) out += ", telephone";
  }
  return out;
}

std::string Degradation::name() const {
  const KindEntry& k = entry_of(*this);
  return std::string(k.name) + ":" + format_number(value) +
         (kind == Kind::kBand ? "-" + format_number(high_hz) : std::string());
}

Degradation Degradation::parse(const std::string& text_in) {
  const std::string text = trimmed(text_in);
  Degradation d;
  if (text == "telephone") return parse("band:300-3400");
  const auto colon = text.find(':');
  if (colon == std::string::npos)
    throw std::invalid_argument("augment: '" + text + "' is not a degradation (" + degradation_kinds() + ")");
  const std::string kind = text.substr(0, colon), arg = text.substr(colon + 1);
  const KindEntry* entry = nullptr;
  for (const KindEntry& k : kKinds)
    if (kind == k.name) entry = &k;
  if (!entry) throw std::invalid_argument("augment: '" + text + "': unknown kind '" + kind + "' (" + degradation_kinds() + ")");
  d.kind = entry->kind;
  d.colour = entry->colour;
  d.codec = entry->codec;
  if (d.kind == Kind::kBand) {
    const auto dash = arg.find('-', 1);
    if (dash == std::string::npos) throw std::invalid_argument("augment: '" + text + "': expected band:LOW-HIGH in Hz");
    d.value = parse_number(arg.substr(0, dash), text);
    d.high_hz = parse_number(arg.substr(dash + 1), text);
  } else {
    d.value = parse_number(arg, text);
  }
  try {
    d.check();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("augment: '" + text + "': " + e.what());
  }
  return d;
}

void Degradation::check() const {
  const KindEntry& k = entry_of(*this);
  const bool ok = kind == Kind::kBand ? value > 0 && high_hz > value : value >= k.low && value <= k.high;
  if (!ok) throw std::invalid_argument(k.range);
}

AugmentConfig AugmentConfig::standard() {
  return parse("white:22,white:12,pink:18,pink:8,brown:15,room:0.4,room:0.65,telephone,speed:0.9,speed:1.1");
}

AugmentConfig AugmentConfig::parse(const std::string& spec_in) {
  const std::string spec = trimmed(spec_in);
  AugmentConfig out;
  if (spec == "none" || spec.empty()) return out;
  if (spec == "standard") return standard();
  std::stringstream list(spec);
  for (std::string item; std::getline(list, item, ',');) {
    if (trimmed(item).empty()) throw std::invalid_argument("augment: empty item in '" + spec + "'");
    out.copies.push_back(Degradation::parse(item));
  }
  return out;
}

std::string AugmentConfig::spec() const {
  if (copies.empty()) return "none";
  std::string s;
  for (const auto& d : copies) s += (s.empty() ? "" : ",") + d.name();
  return s;
}

void AugmentConfig::check() const {
  for (const auto& d : copies) {
    try {
      d.check();
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("augment: '" + d.name() + "': " + e.what());
    }
  }
}

uint64_t copy_seed(uint64_t seed, uint64_t take, uint64_t copy) {
  uint64_t s = seed;
  uint64_t h = splitmix64(s);
  s = h ^ (take * 0xD1B54A32D192ED03ull);
  h = splitmix64(s);
  s = h ^ (copy * 0x8CB92BA72F3D8DD7ull);
  return splitmix64(s);
}

// ---------------------------------------------------------------------------------------------------------
// Building blocks

double active_speech_power(const float* x, size_t n, double rate) {
  check_rate(rate);
  if (n == 0) return 0.0;
  const size_t frame = std::max<size_t>(1, static_cast<size_t>(std::lround(0.02 * rate)));
  std::vector<double> powers;
  for (size_t b = 0; b < n; b += frame) {
    const size_t e = std::min(n, b + frame);
    double s = 0;
    for (size_t i = b; i < e; ++i) s += static_cast<double>(x[i]) * x[i];
    powers.push_back(s / static_cast<double>(e - b));
  }
  const double loudest = *std::max_element(powers.begin(), powers.end());
  if (!(loudest > 0)) return 0.0;
  const double floor = loudest * 1e-4;  // 40 dB below
  double sum = 0;
  size_t count = 0;
  for (double p : powers)
    if (p >= floor) {
      sum += p;
      ++count;
    }
  return sum / static_cast<double>(count);
}

std::vector<float> coloured_noise(size_t n, double rate, NoiseColour colour, uint64_t seed) {
  check_rate(rate);
  Gaussian gauss(seed);
  // Filters settle on discarded noise first (the slowest pole, 5 Hz or 20 Hz, has decayed by then).
  const size_t warm = colour == NoiseColour::kWhite ? 0 : static_cast<size_t>(std::ceil(0.5 * rate));
  std::vector<double> v(n);
  if (colour == NoiseColour::kWhite) {
    for (double& d : v) d = gauss();
  } else if (colour == NoiseColour::kBrown) {
    const double a = std::exp(-2 * kPi * 20 / rate);  // leaky integrator: -6 dB/octave above 20 Hz
    double y = 0;
    for (size_t i = 0; i < warm; ++i) y = a * y + gauss();
    for (double& d : v) d = y = a * y + gauss();
  } else {
    // -3 dB/octave: first-order shelves with poles 1/3 decade apart from 5 Hz and each zero half-way (in
    // log frequency) above its pole; every pole-zero pair steps down 10 log10(10^(1/3)) dB over a third of
    // a decade, -10 dB/decade on average, with ripple well under 0.5 dB.
    std::vector<FirstOrder> sections;
    const double step = std::pow(10.0, 1.0 / 3.0);
    for (double p = 5; p * std::sqrt(step) < 0.45 * rate; p *= step) sections.emplace_back(p, p * std::sqrt(step), rate);
    std::vector<double> x1(sections.size(), 0.0), y1(sections.size(), 0.0);
    auto next = [&]() {
      double s = gauss();
      for (size_t k = 0; k < sections.size(); ++k) {
        const FirstOrder& f = sections[k];
        const double y = f.b0 * s + f.b1 * x1[k] - f.a1 * y1[k];
        x1[k] = s;
        y1[k] = y;
        s = y;
      }
      return s;
    };
    for (size_t i = 0; i < warm; ++i) next();
    for (double& d : v) d = next();
  }
  return scaled(std::move(v), 1.0);
}

std::vector<float> room_impulse_response(double rate, double rt60, uint64_t seed) {
  check_rate(rate);
  if (!(rt60 > 0) || !std::isfinite(rt60)) throw std::invalid_argument("room_impulse_response: RT60 must be positive");
  const size_t n = std::max<size_t>(2, static_cast<size_t>(std::ceil(1.5 * rt60 * rate)));
  Gaussian gauss(seed);
  std::vector<double> tail(n, 0.0);
  const double decay = -3.0 * std::log(10.0) / (rt60 * rate);  // amplitude: 10^(-3 t / RT60)
  double energy = 0;
  for (size_t i = 1; i < n; ++i) {
    tail[i] = gauss() * std::exp(decay * static_cast<double>(i));
    energy += tail[i] * tail[i];
  }
  const double g = energy > 0 ? 1.0 / std::sqrt(energy) : 0.0;  // tail energy = direct energy (0 dB DRR)
  std::vector<float> h(n);
  h[0] = 1.0f;
  for (size_t i = 1; i < n; ++i) h[i] = static_cast<float>(tail[i] * g);
  return h;
}

double reverberation_time(const std::vector<float>& h, double rate) {
  check_rate(rate);
  std::vector<double> edc(h.size() + 1, 0.0);
  for (size_t i = h.size(); i-- > 0;) edc[i] = edc[i + 1] + static_cast<double>(h[i]) * h[i];
  if (!(edc[0] > 0)) throw std::invalid_argument("reverberation_time: silent impulse response");
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  size_t count = 0;
  for (size_t i = 0; i < h.size(); ++i) {
    const double db = 10 * std::log10(edc[i] / edc[0] + 1e-300);
    if (db > -5) continue;
    if (db < -25) break;
    const double t = static_cast<double>(i) / rate;
    sx += t;
    sy += db;
    sxx += t * t;
    sxy += t * db;
    ++count;
  }
  if (count < 2) throw std::invalid_argument("reverberation_time: the decay does not span -5..-25 dB");
  const double slope = (static_cast<double>(count) * sxy - sx * sy) / (static_cast<double>(count) * sxx - sx * sx);
  return -60.0 / slope;
}

std::vector<float> convolve(const std::vector<float>& x, const std::vector<float>& h) {
  std::vector<float> y(x.size(), 0.0f);
  if (x.empty() || h.empty()) return y;
  const int fft = std::max(next_pow2(2 * static_cast<long>(h.size())), 1024);
  const size_t block = static_cast<size_t>(fft) - h.size() + 1;
  RealFft transform(fft);
  const size_t bins = static_cast<size_t>(fft / 2 + 1);
  std::vector<double> buf(static_cast<size_t>(fft), 0.0), out(static_cast<size_t>(fft));
  std::vector<std::complex<double>> H(bins), X(bins);
  std::copy(h.begin(), h.end(), buf.begin());
  transform.forward(buf.data(), H.data());
  std::vector<double> acc(x.size() + static_cast<size_t>(fft), 0.0);
  for (size_t b = 0; b < x.size(); b += block) {
    const size_t e = std::min(x.size(), b + block);
    std::fill(buf.begin(), buf.end(), 0.0);
    std::copy(x.begin() + static_cast<std::ptrdiff_t>(b), x.begin() + static_cast<std::ptrdiff_t>(e), buf.begin());
    transform.forward(buf.data(), X.data());
    for (size_t k = 0; k < bins; ++k) X[k] *= H[k];
    transform.inverse(X.data(), out.data());
    for (size_t i = 0; i < static_cast<size_t>(fft); ++i) acc[b + i] += out[i] / fft;
  }
  for (size_t i = 0; i < x.size(); ++i) y[i] = static_cast<float>(acc[i]);
  return y;
}

// ---------------------------------------------------------------------------------------------------------
// Codecs through libsndfile's virtual I/O (nothing touches the disk)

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

// ---------------------------------------------------------------------------------------------------------

std::vector<float> degrade(const std::vector<float>& x, double rate, const Degradation& d, uint64_t seed) {
  check_rate(rate);
  d.check();
  switch (d.kind) {
    case Degradation::Kind::kNoise: {
      const double speech = active_speech_power(x.data(), x.size(), rate);
      std::vector<float> y = x;
      if (!(speech > 0)) return y;  // silence: no level to set the noise against
      const std::vector<float> w = coloured_noise(x.size(), rate, d.colour, seed);
      const double s = std::sqrt(speech / std::pow(10.0, d.value / 10.0));
      for (size_t i = 0; i < y.size(); ++i) y[i] = static_cast<float>(y[i] + s * w[i]);
      return y;
    }
    case Degradation::Kind::kRoom: {
      std::vector<float> y = convolve(x, room_impulse_response(rate, d.value, seed));
      const double before = active_speech_power(x.data(), x.size(), rate);
      const double after = active_speech_power(y.data(), y.size(), rate);
      if (after > 0) {
        const double g = std::sqrt(before / after);
        for (float& v : y) v = static_cast<float>(v * g);
      }
      return y;
    }
    case Degradation::Kind::kBand: {
      std::vector<double> v(x.begin(), x.end());
      for (const Biquad& b : butterworth4(d.value, rate, true)) b.run(v);
      if (d.high_hz < 0.49 * rate)
        for (const Biquad& b : butterworth4(d.high_hz, rate, false)) b.run(v);
      return std::vector<float>(v.begin(), v.end());
    }
    case Degradation::Kind::kGain: {
      std::vector<float> y = x;
      const double g = std::pow(10.0, d.value / 20.0);
      for (float& v : y) v = static_cast<float>(v * g);
      return y;
    }
    case Degradation::Kind::kSpeed: {
      const size_t m = static_cast<size_t>(std::lround(static_cast<double>(x.size()) / d.value));
      std::vector<float> y(m + 64, 0.0f);
      if (x.empty()) return {};
      SRC_DATA data{};
      data.data_in = x.data();
      data.input_frames = static_cast<long>(x.size());
      data.data_out = y.data();
      data.output_frames = static_cast<long>(y.size());
      data.src_ratio = 1.0 / d.value;
      data.end_of_input = 1;
      const int err = src_simple(&data, SRC_SINC_MEDIUM_QUALITY, 1);
      if (err) throw std::runtime_error(std::string("libsamplerate: ") + src_strerror(err));
      y.resize(m);  // zero-padded if the converter gave fewer
      return y;
    }
    case Degradation::Kind::kCodec: return codec_round_trip(x, rate, d.codec, d.value).samples;
  }
  return x;
}

}  // namespace coverbal::audio

// SPDX-License-Identifier: GPL-3.0-or-later
#include "audio/augment.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include <samplerate.h>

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

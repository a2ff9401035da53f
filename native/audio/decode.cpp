// SPDX-License-Identifier: GPL-3.0-or-later
#include "audio/decode.h"

#if defined(_WIN32)
#define ENABLE_SNDFILE_WINDOWS_PROTOTYPES 1  // sf_wchar_open: UTF-16 file names (common/path.h)
#endif
#include <sndfile.h>
#include <samplerate.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "audio/resampler.h"
#include "common/error.h"
#include "common/path.h"

namespace coverbal::audio {
namespace {

constexpr size_t kBlockFrames = 8192;  // source frames read per block

// Mixed-down mono blocks at the source rate.
class MonoReader {
 public:
  virtual ~MonoReader() = default;
  // Writes up to max mono samples; returns 0 at the end.
  virtual size_t read_mono(float* out, size_t max) = 0;
  virtual void restart() = 0;
};

class SndfileReader final : public MonoReader {
 public:
  SndfileReader(const std::string& path, AudioInfo& info) : path_(path) {
    open(info);
  }
  ~SndfileReader() override {
    if (file_) sf_close(file_);
  }
  size_t read_mono(float* out, size_t max) override {
    const size_t frames = std::min(max, kBlockFrames);
    interleaved_.resize(frames * static_cast<size_t>(channels_));
    const sf_count_t got = sf_readf_float(file_, interleaved_.data(), static_cast<sf_count_t>(frames));
    if (got < 0) throw InputError(path_, std::string("read failed: ") + sf_strerror(file_));
    if (got == 0 && sf_error(file_) != SF_ERR_NO_ERROR)
      throw InputError(path_, std::string("decoding failed: ") + sf_strerror(file_));
    // Float files can hold anything: NaN, infinity or 1e38 would poison every later sum.
    check_samples(interleaved_.data(), static_cast<size_t>(got), channels_, path_, frames_read_);
    mix_down(interleaved_.data(), static_cast<size_t>(got), channels_, out);
    frames_read_ += got;
    return static_cast<size_t>(got);
  }
  void restart() override {
    frames_read_ = 0;
    if (sf_seek(file_, 0, SEEK_SET) < 0) {  // some formats cannot seek: reopen
      sf_close(file_);
      file_ = nullptr;
      AudioInfo unused;
      open(unused);
    }
  }

 private:
  void open(AudioInfo& info) {
    SF_INFO sfinfo{};
#if defined(_WIN32)
    file_ = sf_wchar_open(path_from_utf8(path_).wstring().c_str(), SFM_READ, &sfinfo);
#else
    file_ = sf_open(path_.c_str(), SFM_READ, &sfinfo);
#endif
    if (!file_) throw InputError(path_, std::string("cannot read as audio: ") + sf_strerror(nullptr));
    if (sfinfo.channels < 1 || sfinfo.samplerate < 1) {
      sf_close(file_);
      file_ = nullptr;
      throw InputError(path_, "audio header has no channels or no sample rate");
    }
    // Float files may hold samples beyond +-1; keep them as they are (clipping is the caller's business).
    sf_command(file_, SFC_SET_NORM_FLOAT, nullptr, SF_TRUE);
    channels_ = sfinfo.channels;
    info.source_rate = sfinfo.samplerate;
    info.channels = sfinfo.channels;
    info.source_frames = sfinfo.frames;
    SF_FORMAT_INFO fmt{};
    fmt.format = sfinfo.format & SF_FORMAT_TYPEMASK;
    std::string major = sf_command(nullptr, SFC_GET_FORMAT_INFO, &fmt, sizeof(fmt)) == 0 && fmt.name ? fmt.name : "?";
    SF_FORMAT_INFO sub{};
    sub.format = sfinfo.format & SF_FORMAT_SUBMASK;
    std::string minor = sf_command(nullptr, SFC_GET_FORMAT_INFO, &sub, sizeof(sub)) == 0 && sub.name ? sub.name : "?";
    info.format = major + " / " + minor;
    note_truncation(info, sfinfo);
  }

  // libsndfile trusts the data it finds over a chunk length that runs past the end of the file and says so in
  // its log ("data : 32000 (should be 8000)" for WAV, "SSND : ..." for AIFF): turn that into a warning.
  void note_truncation(AudioInfo& info, const SF_INFO& sfinfo) {
    std::string log(16384, '\0');
    sf_command(file_, SFC_GET_LOG_INFO, log.data(), static_cast<int>(log.size()));
    log.resize(std::strlen(log.c_str()));
    for (const char* chunk : {"\ndata : ", "\nSSND : "}) {
      const size_t at = log.find(chunk);
      if (at == std::string::npos) continue;
      long long declared = 0, actual = 0;
      if (std::sscanf(log.c_str() + at + std::strlen(chunk), "%lld (should be %lld)", &declared, &actual) != 2) continue;
      if (declared <= actual || actual < 0 || sfinfo.samplerate <= 0) continue;
      const double fraction = static_cast<double>(actual) / static_cast<double>(declared);
      const double read_s = static_cast<double>(sfinfo.frames) / sfinfo.samplerate;
      char buf[256];
      std::snprintf(buf, sizeof buf,
                    "the audio data is shorter than the file's header says (truncated file?): read %.2f s, "
                    "%.0f %% of the %.2f s it declares",
                    read_s, 100 * fraction, fraction > 0 ? read_s / fraction : 0.0);
      info.warnings.push_back(path_ + ": " + buf);
      return;
    }
  }

  std::string path_;
  SNDFILE* file_ = nullptr;
  int channels_ = 1;
  sf_count_t frames_read_ = 0;
  std::vector<float> interleaved_;
};

class MemoryReader final : public MonoReader {
 public:
  MemoryReader(const float* samples, size_t n, int channels) : samples_(samples), n_(n), channels_(channels) {}
  size_t read_mono(float* out, size_t max) override {
    const size_t count = std::min(max, n_ - pos_);
    mix_down(samples_ + pos_ * static_cast<size_t>(channels_), count, channels_, out);
    for (size_t i = 0; i < count; ++i)
      if (!std::isfinite(out[i])) out[i] = 0.0f;
    pos_ += count;
    return count;
  }
  void restart() override { pos_ = 0; }

 private:
  const float* samples_;
  size_t n_;
  int channels_;
  size_t pos_ = 0;
};

// Mono reader + streaming libsamplerate conversion.
class ResamplingSource final : public SampleSource {
 public:
  ResamplingSource(std::unique_ptr<MonoReader> reader, AudioInfo info, double output_rate)
      : reader_(std::move(reader)), info_(std::move(info)), output_rate_(output_rate) {
    ratio_ = output_rate_ / info_.source_rate;
    try {
      check_resample_rates(info_.source_rate, output_rate_);
    } catch (const std::invalid_argument& e) {
      throw InputError("", e.what());
    }
    passthrough_ = std::abs(ratio_ - 1.0) < 1e-12;
    if (!passthrough_) {
      int err = 0;
      // audio/resampler.h: fast enough to stay far below the analysis cost.
      state_ = src_new(resampler_converter(), 1, &err);
      if (!state_) throw std::runtime_error(std::string("libsamplerate: ") + src_strerror(err));
    }
    in_.resize(kBlockFrames);
    rewind();
  }
  ~ResamplingSource() override {
    if (state_) src_delete(state_);
  }
  const AudioInfo& info() const override { return info_; }
  double output_rate() const override { return output_rate_; }

  void rewind() override {
    reader_->restart();
    if (state_) src_reset(state_);
    in_begin_ = in_end_ = 0;
    input_done_ = false;
    output_done_ = false;
    // libsamplerate's sinc converters are time-aligned: output k is the signal at k/output_rate.
  }

  size_t read(float* out, size_t max) override {
    if (passthrough_) return reader_->read_mono(out, max);
    size_t written = 0;
    while (written < max && !output_done_) {
      if (in_begin_ == in_end_ && !input_done_) {
        in_end_ = reader_->read_mono(in_.data(), in_.size());
        in_begin_ = 0;
        if (in_end_ == 0) input_done_ = true;
      }
      SRC_DATA d{};
      d.data_in = in_.data() + in_begin_;
      d.input_frames = static_cast<long>(in_end_ - in_begin_);
      d.data_out = out + written;
      d.output_frames = static_cast<long>(max - written);
      d.end_of_input = input_done_ ? 1 : 0;
      d.src_ratio = ratio_;
      const int err = src_process(state_, &d);
      if (err) throw std::runtime_error(std::string("libsamplerate: ") + src_strerror(err));
      in_begin_ += static_cast<size_t>(d.input_frames_used);
      written += static_cast<size_t>(d.output_frames_gen);
      if (input_done_ && d.output_frames_gen == 0) output_done_ = true;
    }
    return written;
  }

 private:
  std::unique_ptr<MonoReader> reader_;
  AudioInfo info_;
  double output_rate_;
  double ratio_ = 1;
  bool passthrough_ = false;
  SRC_STATE* state_ = nullptr;
  std::vector<float> in_;
  size_t in_begin_ = 0, in_end_ = 0;
  bool input_done_ = false, output_done_ = false;
};

void check_output_rate(double output_rate) {
  if (!(output_rate >= 8000 && output_rate <= 192000))
    throw std::invalid_argument("analysis rate must be in [8000, 192000] Hz");
}

}  // namespace

void mix_down(const float* interleaved, std::size_t frames, int channels, float* out) {
  if (channels == 1) {
    std::copy(interleaved, interleaved + frames, out);
    return;
  }
  const float scale = 1.0f / static_cast<float>(channels);
  for (std::size_t i = 0; i < frames; ++i) {
    const float* frame = interleaved + i * static_cast<std::size_t>(channels);
    float sum = 0;
    for (int c = 0; c < channels; ++c) sum += frame[c];
    out[i] = sum * scale;
  }
}

void refuse_sample(const std::string& source, int64_t frame, int channel, int channels, float value) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "sample %lld%s is %s; audio samples must be finite and within +-%g",
                static_cast<long long>(frame), channels > 1 ? (" (channel " + std::to_string(channel) + ")").c_str() : "",
                std::isnan(value) ? "NaN" : std::isinf(value) ? "infinite" : std::to_string(value).c_str(),
                static_cast<double>(kMaxSampleMagnitude));
  throw InputError(source, buf);
}

void check_samples(const float* interleaved, std::size_t frames, int channels, const std::string& source,
                   int64_t first_frame) {
  const std::size_t c = static_cast<std::size_t>(std::max(channels, 1)), total = frames * c;
  for (std::size_t i = 0; i < total; ++i)
    if (!(std::abs(interleaved[i]) <= kMaxSampleMagnitude))
      refuse_sample(source, first_frame + static_cast<int64_t>(i / c), static_cast<int>(i % c), channels, interleaved[i]);
}

std::unique_ptr<SampleSource> open_file_source(const std::string& path, double output_rate) {
  check_output_rate(output_rate);
  AudioInfo info;
  auto reader = std::make_unique<SndfileReader>(path, info);
  try {
    return std::make_unique<ResamplingSource>(std::move(reader), info, output_rate);
  } catch (const InputError& e) {
    throw InputError(path, e.what());
  }
}

std::unique_ptr<SampleSource> memory_source(const float* samples, size_t n, int channels, double rate,
                                            double output_rate) {
  check_output_rate(output_rate);
  if (channels < 1) throw std::invalid_argument("memory_source: channels must be >= 1");
  if (!(rate > 0) || !std::isfinite(rate)) throw std::invalid_argument("memory_source: sample rate must be > 0");
  if (n > 0 && !samples) throw std::invalid_argument("memory_source: null samples");
  AudioInfo info;
  info.source_rate = rate;
  info.channels = channels;
  info.source_frames = static_cast<int64_t>(n);
  info.format = "memory";
  return std::make_unique<ResamplingSource>(std::make_unique<MemoryReader>(samples, n, channels), info,
                                            output_rate);
}

size_t CachedSource::read(float* out, size_t max) {
  if (replaying_) {
    const size_t count = std::min(max, cache_.size() - position_);
    std::copy(cache_.begin() + static_cast<std::ptrdiff_t>(position_),
              cache_.begin() + static_cast<std::ptrdiff_t>(position_ + count), out);
    position_ += count;
    return count;
  }
  if (caching_ && cache_.capacity() == 0) {  // one allocation instead of repeated growth
    const double expected = inner_.info().duration_s() * inner_.output_rate() + 4096;
    cache_.reserve(static_cast<size_t>(std::min(static_cast<double>(max_samples_), std::max(0.0, expected))));
  }
  const size_t got = inner_.read(out, max);
  if (caching_) {
    if (got == 0) {
      complete_ = true;
      caching_ = false;
    } else if (cache_.size() + got > max_samples_) {
      caching_ = false;
      std::vector<float>().swap(cache_);
    } else {
      cache_.insert(cache_.end(), out, out + got);
    }
  }
  return got;
}

void CachedSource::rewind() {
  position_ = 0;
  if (complete_) {
    replaying_ = true;
    return;
  }
  caching_ = false;
  std::vector<float>().swap(cache_);
  inner_.rewind();
}

std::vector<float> read_all(SampleSource& source) {
  std::vector<float> all;
  std::vector<float> block(16384);
  for (;;) {
    const size_t got = source.read(block.data(), block.size());
    if (got == 0) break;
    all.insert(all.end(), block.begin(), block.begin() + static_cast<std::ptrdiff_t>(got));
  }
  return all;
}

}  // namespace coverbal::audio

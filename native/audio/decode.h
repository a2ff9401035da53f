// SPDX-License-Identifier: GPL-3.0-or-later
// Audio input for feature extraction: any file libsndfile reads, or samples in memory, mixed down to mono
// and resampled (libsamplerate, band-limited sinc) to the analysis rate, delivered in blocks so memory stays
// bounded however long the recording is.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace coverbal::audio {

// Largest sample magnitude accepted (full scale is 1; float files may go beyond it, but 80 dB beyond is not
// audio, and squares of such values overflow the energy measures). Files and in-memory samples beyond it,
// or holding NaN or infinity, are refused naming the sample.
inline constexpr float kMaxSampleMagnitude = 1e4f;

// Throws InputError naming `source` for the first sample of interleaved [frames][channels] that is NaN, infinite
// or beyond kMaxSampleMagnitude: "sample F (channel C) is X; ...", F counted from first_frame (a stream's
// samples so far), the channel said only for more than one. The one check of files, arrays and streams.
void check_samples(const float* interleaved, std::size_t frames, int channels, const std::string& source,
                   int64_t first_frame = 0);
// Interleaved [frames][channels] -> mono out[frames], the mean of the channels (the one mixdown of files, arrays and
// streams). out may be interleaved itself when channels == 1.
void mix_down(const float* interleaved, std::size_t frames, int channels, float* out);
[[noreturn]] void refuse_sample(const std::string& source, int64_t frame, int channel, int channels, float value);

// What the source holds before conversion.
struct AudioInfo {
  double source_rate = 0;    // Hz
  int channels = 0;          // mixed down by averaging all channels
  int64_t source_frames = 0; // samples per channel
  std::string format;        // libsndfile's description, "memory" for in-memory buffers
  // Problems the reader worked around, for the caller to show (CLI, Python, add-on report), e.g. a file
  // whose data is shorter than its header says: what is there is read, and the warning says how much.
  std::vector<std::string> warnings;
  double duration_s() const { return source_rate > 0 ? static_cast<double>(source_frames) / source_rate : 0.0; }
};

// A mono stream at the analysis rate. read() fills up to `max` samples and returns how many it wrote;
// 0 means end of stream. rewind() restarts from sample 0 (the feature extractor makes two passes).
// Sample k of the output corresponds to time k / output_rate (the resampler's delay is compensated).
class SampleSource {
 public:
  virtual ~SampleSource() = default;
  virtual size_t read(float* out, size_t max) = 0;
  virtual void rewind() = 0;
  virtual const AudioInfo& info() const = 0;
  virtual double output_rate() const = 0;
};

// Opens `path` with libsndfile. Throws InputError (naming the file) for missing, unreadable, corrupt,
// non-audio or empty files, and from read() for a sample that is not finite or beyond kMaxSampleMagnitude.
std::unique_ptr<SampleSource> open_file_source(const std::string& path, double output_rate);

// Interleaved samples [n][channels] at `rate`, borrowed (the caller keeps them alive). n may be 0.
// Throws std::invalid_argument for channels < 1 or a non-positive/non-finite rate.
std::unique_ptr<SampleSource> memory_source(const float* samples, size_t n, int channels, double rate,
                                            double output_rate);

// Wraps `inner` so that rewind() replays the first pass from memory instead of decoding and resampling
// again, as long as the stream is at most max_samples long (beyond that the cache is dropped and rewind()
// falls back to inner->rewind(): memory stays bounded by 4 * max_samples bytes).
class CachedSource final : public SampleSource {
 public:
  CachedSource(SampleSource& inner, size_t max_samples) : inner_(inner), max_samples_(max_samples) {}
  size_t read(float* out, size_t max) override;
  void rewind() override;
  const AudioInfo& info() const override { return inner_.info(); }
  double output_rate() const override { return inner_.output_rate(); }
  bool replaying() const { return replaying_; }

 private:
  SampleSource& inner_;
  size_t max_samples_;
  std::vector<float> cache_;
  bool caching_ = true;    // still recording the first pass
  bool complete_ = false;  // first pass ended within the limit
  bool replaying_ = false;
  size_t position_ = 0;
};

// Reads a whole source (tests, small files only: memory grows with the duration).
std::vector<float> read_all(SampleSource& source);

}  // namespace coverbal::audio

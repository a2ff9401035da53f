// SPDX-License-Identifier: GPL-3.0-or-later
// A lossy codec round trip in memory, as the augmentation's `codec` degradation uses it (audio/augment.h): the
// signal encoded by libsndfile (MP3 through LAME, Ogg Vorbis, Opus) at a bit rate, decoded again through its virtual
// I/O (nothing touches the disk), realigned by the best cross-correlation within 0.3 s and cut or padded to the
// input's length.
#pragma once

#include <vector>

namespace coverbal::audio {

enum class Codec { kMp3, kOgg, kOpus };

// A codec round trip (see the header comment) and the bit rate the encoded stream had, in kbit/s. Throws
// std::runtime_error naming the codec if this libsndfile cannot encode it or fails.
struct CodecRoundTrip {
  std::vector<float> samples;  // [n]
  double kbps = 0;
};
CodecRoundTrip codec_round_trip(const std::vector<float>& x, double rate, Codec codec, double kbps);

}  // namespace coverbal::audio

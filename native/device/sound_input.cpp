// SPDX-License-Identifier: GPL-3.0-or-later
#include "device/sound_input.h"

#include <stdexcept>

#include "common/error.h"
#include "device/portaudio_api.h"

namespace coverbal::device {

#ifdef COVERBAL_HAVE_PORTAUDIO
namespace {

[[noreturn]] void cannot_start(const PortAudioApi& pa, PaError e) {
  throw std::runtime_error(std::string("PortAudio cannot start: ") + pa.error_text(e));
}

// PortAudio started for the lifetime of a scope (Pa_Initialize / Pa_Terminate nest).
struct Started {
  const PortAudioApi& pa = portaudio();
  Started() {
    const PaError e = pa.initialize();
    if (e != paNoError) cannot_start(pa, e);
  }
  ~Started() { pa.terminate(); }
};

std::vector<InputDevice> list_devices(const PortAudioApi& pa) {
  std::vector<InputDevice> out;
  const int n = pa.device_count();
  for (int i = 0; i < n; ++i) {
    const PaDeviceInfo* d = pa.device_info(i);
    if (!d || d->maxInputChannels < 1) continue;
    const PaHostApiInfo* api = pa.host_api_info(d->hostApi);
    out.push_back({i, d->name ? d->name : "", api && api->name ? api->name : "", d->maxInputChannels,
                   d->defaultSampleRate});
  }
  return out;
}

std::string names(const std::vector<InputDevice>& devices) {
  std::string s;
  for (const InputDevice& d : devices) s += (s.empty() ? "" : ", ") + ("'" + d.name + "'");
  return s.empty() ? "none" : s;
}

}  // namespace

bool sound_input_built() { return true; }

std::vector<InputDevice> input_devices() {
  Started pa;
  return list_devices(pa.pa);
}

SoundInput::SoundInput(const std::string& name, double rate, int channels) : channels_(channels), rate_(rate) {
  if (!(rate > 0) || channels < 1) throw std::invalid_argument("sound input: rate and channels must be positive");
  const PortAudioApi& pa = portaudio();
  PaError e = pa.initialize();
  if (e != paNoError) cannot_start(pa, e);
  try {
    const std::vector<InputDevice> devices = list_devices(pa);
    int index = -1;
    if (name.empty()) {
      index = pa.default_input_device();
      if (index == paNoDevice) throw InputError("sound input", "no default input device (devices: " + names(devices) + ")");
    } else {
      for (const InputDevice& d : devices)
        if (d.name == name) index = d.index;
      for (const InputDevice& d : devices)
        if (index < 0 && d.name.find(name) != std::string::npos) index = d.index;
      if (index < 0) throw InputError("device:" + name, "no such input device (devices: " + names(devices) + ")");
    }
    name_ = pa.device_info(index)->name;
    PaStreamParameters p{};
    p.device = index;
    p.channelCount = channels;
    p.sampleFormat = paInt16;  // what every device gives (a microphone's own format); floats are made here
    p.suggestedLatency = pa.device_info(index)->defaultLowInputLatency;
    PaStream* s = nullptr;
    e = pa.open_stream(&s, &p, nullptr, rate, paFramesPerBufferUnspecified, paNoFlag, nullptr, nullptr);
    if (e != paNoError)
      throw InputError("device:" + name_, "cannot open it at " + std::to_string(rate) + " Hz, " +
                                              std::to_string(channels) + " channel(s): " + pa.error_text(e));
    e = pa.start_stream(s);
    if (e != paNoError) {
      pa.close_stream(s);
      throw InputError("device:" + name_, std::string("cannot start it: ") + pa.error_text(e));
    }
    stream_ = s;
  } catch (...) {
    pa.terminate();
    throw;
  }
}

SoundInput::~SoundInput() {
  const PortAudioApi& pa = portaudio();  // loaded: the constructor succeeded
  pa.stop_stream(static_cast<PaStream*>(stream_));
  pa.close_stream(static_cast<PaStream*>(stream_));
  pa.terminate();
}

long SoundInput::read(float* out, std::size_t frames) {
  const PortAudioApi& pa = portaudio();
  buffer_.resize(frames * static_cast<std::size_t>(channels_));
  const PaError e = pa.read_stream(static_cast<PaStream*>(stream_), buffer_.data(), static_cast<unsigned long>(frames));
  for (std::size_t i = 0; i < buffer_.size(); ++i) {
    out[i] = static_cast<float>(buffer_[i]) / 32768.0f;
    heard_ = heard_ || buffer_[i] != 0;
  }
  frames_read_ += frames;
  if (e == paInputOverflowed)
    ++overflows_;
  else if (e != paNoError)
    throw InputError("device:" + name_, std::string("read failed: ") + pa.error_text(e));
  return overflows_;
}

#else

namespace {
const char* kNotBuilt = "this build of coverbal has no sound-device input (built without PortAudio)";
}

bool sound_input_built() { return false; }

std::vector<InputDevice> input_devices() { throw std::invalid_argument(kNotBuilt); }

SoundInput::SoundInput(const std::string&, double, int) { throw std::invalid_argument(kNotBuilt); }

SoundInput::~SoundInput() = default;

long SoundInput::read(float*, std::size_t) { return 0; }

#endif

bool SoundInput::silent() const {
  return !heard_ && static_cast<double>(frames_read_) >= kSilentInputSeconds * rate_;
}

std::string SoundInput::silence_warning() const {
  if (!silent()) return "";
  return "the sound device '" + name_ + "' gives only digital silence (every sample 0): it is muted or disconnected, "
         "or this program was not allowed the microphone (macOS gives such a program silence: allow the program, or "
         "the Terminal it was started from, under System Settings > Privacy & Security > Microphone; Blender, which "
         "does not ask, hears the microphone when started from an allowed Terminal)";
}

}  // namespace coverbal::device

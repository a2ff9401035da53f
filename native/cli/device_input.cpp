// SPDX-License-Identifier: GPL-3.0-or-later
#include "cli/device_input.h"

#include <stdexcept>

#include "common/error.h"

#ifdef COVERBAL_HAVE_PORTAUDIO
#include <portaudio.h>
#endif

namespace coverbal::cli {

#ifdef COVERBAL_HAVE_PORTAUDIO
namespace {

// PortAudio started for the lifetime of a scope (Pa_Initialize / Pa_Terminate nest).
struct PortAudio {
  PortAudio() {
    const PaError e = Pa_Initialize();
    if (e != paNoError) throw std::runtime_error(std::string("PortAudio cannot start: ") + Pa_GetErrorText(e));
  }
  ~PortAudio() { Pa_Terminate(); }
};

std::vector<InputDevice> list_devices() {
  std::vector<InputDevice> out;
  const int n = Pa_GetDeviceCount();
  for (int i = 0; i < n; ++i) {
    const PaDeviceInfo* d = Pa_GetDeviceInfo(i);
    if (!d || d->maxInputChannels < 1) continue;
    const PaHostApiInfo* api = Pa_GetHostApiInfo(d->hostApi);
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

bool device_input_available() { return true; }

std::vector<InputDevice> input_devices() {
  PortAudio pa;
  return list_devices();
}

DeviceInput::DeviceInput(const std::string& name, double rate, int channels) {
  PaError e = Pa_Initialize();
  if (e != paNoError) throw std::runtime_error(std::string("PortAudio cannot start: ") + Pa_GetErrorText(e));
  try {
    const std::vector<InputDevice> devices = list_devices();
    int index = -1;
    if (name.empty()) {
      index = Pa_GetDefaultInputDevice();
      if (index == paNoDevice) throw InputError("sound input", "no default input device (devices: " + names(devices) + ")");
    } else {
      for (const InputDevice& d : devices)
        if (d.name == name) index = d.index;
      for (const InputDevice& d : devices)
        if (index < 0 && d.name.find(name) != std::string::npos) index = d.index;
      if (index < 0) throw InputError("device:" + name, "no such input device (devices: " + names(devices) + ")");
    }
    name_ = Pa_GetDeviceInfo(index)->name;
    PaStreamParameters p{};
    p.device = index;
    p.channelCount = channels;
    p.sampleFormat = paInt16;  // what every device gives (a microphone's own format); floats are made here
    p.suggestedLatency = Pa_GetDeviceInfo(index)->defaultLowInputLatency;
    PaStream* s = nullptr;
    e = Pa_OpenStream(&s, &p, nullptr, rate, paFramesPerBufferUnspecified, paNoFlag, nullptr, nullptr);
    if (e != paNoError)
      throw InputError("device:" + name_, "cannot open it at " + std::to_string(rate) + " Hz, " +
                                              std::to_string(channels) + " channel(s): " + Pa_GetErrorText(e));
    e = Pa_StartStream(s);
    if (e != paNoError) {
      Pa_CloseStream(s);
      throw InputError("device:" + name_, std::string("cannot start it: ") + Pa_GetErrorText(e));
    }
    stream_ = s;
    channels_ = channels;
  } catch (...) {
    Pa_Terminate();
    throw;
  }
}

DeviceInput::~DeviceInput() {
  if (stream_) {
    Pa_StopStream(static_cast<PaStream*>(stream_));
    Pa_CloseStream(static_cast<PaStream*>(stream_));
  }
  Pa_Terminate();
}

long DeviceInput::read(float* out, std::size_t frames) {
  buffer_.resize(frames * static_cast<std::size_t>(channels_));
  const PaError e = Pa_ReadStream(static_cast<PaStream*>(stream_), buffer_.data(), static_cast<unsigned long>(frames));
  for (std::size_t i = 0; i < buffer_.size(); ++i) out[i] = static_cast<float>(buffer_[i]) / 32768.0f;
  if (e == paInputOverflowed)
    ++overflows_;
  else if (e != paNoError)
    throw InputError("device:" + name_, std::string("read failed: ") + Pa_GetErrorText(e));
  return overflows_;
}

#else

bool device_input_available() { return false; }

std::vector<InputDevice> input_devices() {
  throw std::invalid_argument("this build of coverbal has no sound-device input (built without PortAudio)");
}

DeviceInput::DeviceInput(const std::string&, double, int) {
  throw std::invalid_argument("this build of coverbal has no sound-device input (built without PortAudio): pipe "
                              "raw samples into --input -");
}

DeviceInput::~DeviceInput() = default;

long DeviceInput::read(float*, std::size_t) { return 0; }

#endif

}  // namespace coverbal::cli

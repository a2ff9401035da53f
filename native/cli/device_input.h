// SPDX-License-Identifier: GPL-3.0-or-later
// A sound device as `coverbal stream`'s input (cli/cmd_stream.cpp): PortAudio's blocking read of 16-bit samples from
// an input device (a microphone; on Linux any ALSA PCM, e.g. one an ~/.asoundrc defines; on Windows the MME and WASAPI
// devices). Builds without PortAudio (COVERBAL_HAVE_PORTAUDIO unset: the macOS build) refuse it saying so.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace coverbal::cli {

struct InputDevice {
  int index = -1;
  std::string name;
  std::string host_api;  // e.g. "ALSA"
  int max_channels = 0;
  double default_rate = 0;
};

bool device_input_available();
// Every device with input channels. std::runtime_error if PortAudio cannot start.
std::vector<InputDevice> input_devices();

class DeviceInput {
 public:
  // `name`: "" for the default input device, else a device whose name equals it (or, failing that, contains it).
  // InputError naming the device (and listing the ones there are) when there is no such device or it cannot be
  // opened at `rate` Hz with `channels` channels.
  DeviceInput(const std::string& name, double rate, int channels);
  ~DeviceInput();
  DeviceInput(const DeviceInput&) = delete;
  DeviceInput& operator=(const DeviceInput&) = delete;
  // Blocks until `frames` sample frames (interleaved floats, [frames][channels]) were read. Returns how many input
  // overflows (samples the device dropped because they were not read in time) happened so far.
  long read(float* out, std::size_t frames);
  const std::string& name() const { return name_; }

 private:
  std::string name_;
#ifdef COVERBAL_HAVE_PORTAUDIO  // (a build without PortAudio refuses devices in the constructor)
  void* stream_ = nullptr;  // PaStream
  int channels_ = 1;
  long overflows_ = 0;
  std::vector<short> buffer_;
#endif
};

}  // namespace coverbal::cli

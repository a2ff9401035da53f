// SPDX-License-Identifier: GPL-3.0-or-later
// A sound device as live input (`coverbal stream --input device`, cli/cmd_stream.cpp; Python's SoundInput, Live
// Gestures' microphone in the add-on): PortAudio's blocking read of 16-bit samples from an input device (a
// microphone; on Linux any ALSA PCM, e.g. one an ~/.asoundrc defines; on Windows the MME and WASAPI devices; on macOS
// CoreAudio's). On Linux and macOS PortAudio is loaded when a device is first asked for (device/portaudio_api.h): a
// machine without it gets an error saying what to install. Builds without PortAudio (COVERBAL_HAVE_PORTAUDIO unset: a
// Linux build without its header) refuse devices saying so.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace coverbal::device {

struct InputDevice {
  int index = -1;
  std::string name;
  std::string host_api;  // e.g. "ALSA"
  int max_channels = 0;
  double default_rate = 0;
};

// A device that gave nothing but exact zeros for this long is taken for silent: a real microphone always hears some
// noise, while a muted or disconnected one, or one the system keeps from a program that was not allowed it (macOS
// gives such a program zeros), gives digital silence.
constexpr double kSilentInputSeconds = 1.0;

// Whether this build can read sound devices at all (PortAudio may still be missing at run time on Linux).
bool sound_input_built();
// Every device with input channels. std::runtime_error if PortAudio cannot be loaded or cannot start.
std::vector<InputDevice> input_devices();

class SoundInput {
 public:
  // `name`: "" for the default input device, else a device whose name equals it (or, failing that, contains it).
  // InputError naming the device (and listing the ones there are) when there is no such device or it cannot be
  // opened at `rate` Hz with `channels` channels; std::runtime_error where PortAudio cannot be loaded.
  SoundInput(const std::string& name, double rate, int channels);
  ~SoundInput();
  SoundInput(const SoundInput&) = delete;
  SoundInput& operator=(const SoundInput&) = delete;
  // Blocks until `frames` sample frames (interleaved floats in [-1, 1), [frames][channels]) were read. Returns how
  // many input overflows (samples the device dropped because they were not read in time) happened so far. The buffer
  // it converts from is kept: no allocation once a read of that size was made.
  long read(float* out, std::size_t frames);
  // Whether the device gave only exact zeros for kSilentInputSeconds (false for good once a sample was not zero).
  bool silent() const;
  // What that means and what to do, naming the device, while silent(); "" otherwise.
  std::string silence_warning() const;
  const std::string& name() const { return name_; }
  int channels() const { return channels_; }
  double rate() const { return rate_; }

 private:
  std::string name_;
  int channels_ = 1;
  double rate_ = 0;
  long overflows_ = 0;
  std::size_t frames_read_ = 0;
  bool heard_ = false;  // a sample that was not zero arrived
  void* stream_ = nullptr;  // PaStream (a build without PortAudio refuses devices in the constructor)
  std::vector<short> buffer_;
};

}  // namespace coverbal::device

// SPDX-License-Identifier: GPL-3.0-or-later
// The PortAudio calls sound_input.cpp makes, as one table of function pointers. Where the build links PortAudio (the
// Windows build: static) the table holds its functions; where it only has its header (Linux and macOS:
// COVERBAL_PORTAUDIO_DYNAMIC names the shared library, "libportaudio.so.2" / "libportaudio.2.dylib") the library is
// loaded on first use with dlopen (on macOS also from Homebrew's and MacPorts' lib folders; COVERBAL_PORTAUDIO_LIBRARY
// in the environment names another), so neither the module nor the CLI needs PortAudio to load, and a machine
// without it gets an error saying what to install when it asks for a device, not a module that fails to import. On
// Linux ALSA's and JACK's own messages about the cards and servers they probe are kept off stderr
// (COVERBAL_SOUND_MESSAGES=1 lets them through).
#pragma once

#ifdef COVERBAL_HAVE_PORTAUDIO
#include <portaudio.h>

namespace coverbal::device {

struct PortAudioApi {
  decltype(&Pa_Initialize) initialize;
  decltype(&Pa_Terminate) terminate;
  decltype(&Pa_GetErrorText) error_text;
  decltype(&Pa_GetDeviceCount) device_count;
  decltype(&Pa_GetDeviceInfo) device_info;
  decltype(&Pa_GetHostApiInfo) host_api_info;
  decltype(&Pa_GetDefaultInputDevice) default_input_device;
  decltype(&Pa_OpenStream) open_stream;
  decltype(&Pa_StartStream) start_stream;
  decltype(&Pa_StopStream) stop_stream;
  decltype(&Pa_CloseStream) close_stream;
  decltype(&Pa_ReadStream) read_stream;
};

// The table, loaded once (thread-safe). std::runtime_error naming the library and what to install where it cannot
// be loaded or lacks a function.
const PortAudioApi& portaudio();

}  // namespace coverbal::device
#endif

// SPDX-License-Identifier: GPL-3.0-or-later
#include "device/portaudio_api.h"

#ifdef COVERBAL_HAVE_PORTAUDIO
#include <array>
#include <stdexcept>
#include <string>
#include <type_traits>

#ifdef COVERBAL_PORTAUDIO_DYNAMIC
#include <dlfcn.h>

#include <cstdlib>
#endif

namespace coverbal::device {

namespace {

#ifdef COVERBAL_PORTAUDIO_DYNAMIC
// ALSA and JACK print to stderr about every card and server they probe while PortAudio lists devices (dozens of lines
// on a machine without a sound card or a JACK server: Blender's console, the CLI's stderr). Their handlers are set
// to these, unless COVERBAL_SOUND_MESSAGES is set; what goes wrong for the device asked for is still reported, by
// PortAudio's error codes.
#ifdef __linux__
void silent_alsa(const char*, int, const char*, int, const char*, ...) {}
void silent_jack(const char*) {}
#endif

void quiet_sound_libraries() {
#ifdef __linux__
  const char* wanted = std::getenv("COVERBAL_SOUND_MESSAGES");
  if (wanted && *wanted) return;
  // Both are loaded with PortAudio (as its dependencies, where it was built with them): found, not loaded, here.
  if (void* alsa = dlopen("libasound.so.2", RTLD_NOW | RTLD_NOLOAD)) {
    using Handler = void (*)(const char*, int, const char*, int, const char*, ...);
    if (void* f = dlsym(alsa, "snd_lib_error_set_handler")) reinterpret_cast<int (*)(Handler)>(f)(&silent_alsa);
  }
  if (void* jack = dlopen("libjack.so.0", RTLD_NOW | RTLD_NOLOAD)) {
    for (const char* name : {"jack_set_error_function", "jack_set_info_function"})
      if (void* f = dlsym(jack, name)) reinterpret_cast<void (*)(void (*)(const char*))>(f)(&silent_jack);
  }
#endif
}

#ifdef __APPLE__
// Where macOS' package managers put the library: Homebrew on Apple silicon, Homebrew on Intel, MacPorts. None is on
// the loader's own search path for a program Blender starts, so a bare name is looked for in each of them after it.
constexpr std::array<const char*, 3> kLibraryFolders = {"/opt/homebrew/lib/", "/usr/local/lib/", "/opt/local/lib/"};
constexpr const char* kInstallHint = "install it: Homebrew `brew install portaudio`, MacPorts `port install portaudio`";
#else
constexpr std::array<const char*, 0> kLibraryFolders = {};
constexpr const char* kInstallHint = "install it: Debian/Ubuntu libportaudio2, Fedora portaudio, Arch portaudio";
#endif

// dlopen of `path`, then (a bare name only) of it in each of kLibraryFolders; nullptr and the first error if none.
void* open_library(const std::string& path, std::string& error) {
  void* lib = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!lib) {
    const char* why = dlerror();
    error = why ? why : path;
  }
  if (lib || path.find('/') != std::string::npos) return lib;
  for (const char* folder : kLibraryFolders) {
    if ((lib = dlopen((folder + path).c_str(), RTLD_NOW | RTLD_LOCAL))) return lib;
    dlerror();
  }
  return nullptr;
}

PortAudioApi load() {
  // COVERBAL_PORTAUDIO_LIBRARY may name another build of it (a path, or a name the loader looks up).
  const char* given = std::getenv("COVERBAL_PORTAUDIO_LIBRARY");
  const std::string path = given && *given ? given : COVERBAL_PORTAUDIO_DYNAMIC;
  std::string why;
  void* lib = open_library(path, why);
  if (!lib)
    throw std::runtime_error("sound-device input needs PortAudio, which could not be loaded (" + why + "); " +
                             kInstallHint);
  // Never closed: the table outlives every caller.
  PortAudioApi api{};
  const auto get = [&](auto& slot, const char* name) {
    void* f = dlsym(lib, name);
    if (!f) throw std::runtime_error(path + " has no " + name + ": not PortAudio v19");
    slot = reinterpret_cast<std::remove_reference_t<decltype(slot)>>(f);
  };
  get(api.initialize, "Pa_Initialize");
  get(api.terminate, "Pa_Terminate");
  get(api.error_text, "Pa_GetErrorText");
  get(api.device_count, "Pa_GetDeviceCount");
  get(api.device_info, "Pa_GetDeviceInfo");
  get(api.host_api_info, "Pa_GetHostApiInfo");
  get(api.default_input_device, "Pa_GetDefaultInputDevice");
  get(api.open_stream, "Pa_OpenStream");
  get(api.start_stream, "Pa_StartStream");
  get(api.stop_stream, "Pa_StopStream");
  get(api.close_stream, "Pa_CloseStream");
  get(api.read_stream, "Pa_ReadStream");
  quiet_sound_libraries();
  return api;
}
#else
PortAudioApi load() {
  return {&Pa_Initialize,     &Pa_Terminate,     &Pa_GetErrorText,           &Pa_GetDeviceCount,
          &Pa_GetDeviceInfo,  &Pa_GetHostApiInfo, &Pa_GetDefaultInputDevice, &Pa_OpenStream,
          &Pa_StartStream,    &Pa_StopStream,    &Pa_CloseStream,            &Pa_ReadStream};
}
#endif

}  // namespace

const PortAudioApi& portaudio() {
  static const PortAudioApi api = load();  // a failed load throws and is tried again on the next call
  return api;
}

}  // namespace coverbal::device
#endif

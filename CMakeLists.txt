# Coverbal: speech-driven coverbal gesture synthesis (Chiu & Marsella 2014) for Blender.
# SPDX-License-Identifier: GPL-3.0-or-later
cmake_minimum_required(VERSION 3.20)
project(coverbal VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)  # the static core is linked into the Python module
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Instruction-set level. The portable default runs on every x86-64 CPU of the last ~12 years;
# `native` tunes for the build machine (never ship that in an add-on zip).
set(COVERBAL_ISA "x86-64-v2" CACHE STRING "Instruction set: x86-64, x86-64-v2, x86-64-v3, native, or none")
set_property(CACHE COVERBAL_ISA PROPERTY STRINGS x86-64 x86-64-v2 x86-64-v3 native none)
option(COVERBAL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(COVERBAL_BUILD_PYTHON "Build the _coverbal Python module" ON)
option(COVERBAL_BUILD_TESTS "Build GoogleTest unit tests" ON)
option(COVERBAL_BUILD_BENCH "Build Google Benchmark programs" ON)
option(COVERBAL_BUILD_FUZZERS "Build the libFuzzer targets (clang; scripts/fuzz.sh)" OFF)

add_library(coverbal_options INTERFACE)
if(NOT COVERBAL_ISA STREQUAL "none" AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set(_isa "${COVERBAL_ISA}")
  if(COVERBAL_PLATFORM)  # zig cc (cmake/toolchains/zig.cmake) spells the CPU models with underscores
    string(REPLACE "-" "_" _isa "${_isa}")
  endif()
  target_compile_options(coverbal_options INTERFACE -march=${_isa})
endif()
target_compile_options(coverbal_options INTERFACE -Wall -Wextra -Wpedantic -Wshadow)
# M_PI and friends from <cmath> on Windows (glibc and macOS declare them without asking).
target_compile_definitions(coverbal_options INTERFACE $<$<PLATFORM_ID:Windows>:_USE_MATH_DEFINES>)
if(COVERBAL_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "COVERBAL_BUILD_FUZZERS needs clang (CC=clang CXX=clang++)")
  endif()
  # Every library carries coverage instrumentation so libFuzzer sees inside the parsers; code no fuzzer runs (the
  # unit tests: target property COVERBAL_NO_FUZZ_COVERAGE) compiles without it, a fifth faster.
  target_compile_options(coverbal_options INTERFACE
    $<$<NOT:$<BOOL:$<TARGET_PROPERTY:COVERBAL_NO_FUZZ_COVERAGE>>>:-fsanitize=fuzzer-no-link>)
endif()
if(COVERBAL_SANITIZE)
  target_compile_options(coverbal_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                         -fno-sanitize-recover=undefined)
  target_link_options(coverbal_options INTERFACE -fsanitize=address,undefined)
endif()

# The real FFT of the feature analysers (native/audio/dsp.h): FFTW 3 on Linux, where Debian has it and it is the
# faster one; Eigen's header-only FFT module (KISS FFT) elsewhere. docs/platforms.md gives the measured costs.
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  set(_fft_default fftw)
else()
  set(_fft_default eigen)
endif()
set(COVERBAL_FFT "${_fft_default}" CACHE STRING "Real FFT implementation: fftw or eigen")
set_property(CACHE COVERBAL_FFT PROPERTY STRINGS fftw eigen)
if(NOT COVERBAL_FFT MATCHES "^(fftw|eigen)$")
  message(FATAL_ERROR "COVERBAL_FFT must be fftw or eigen, not '${COVERBAL_FFT}'")
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
# Third-party libraries as three interface targets the concerns link: coverbal_dep_sndfile, coverbal_dep_samplerate,
# coverbal_dep_lapack (and PkgConfig::FFTW for COVERBAL_FFT=fftw). docs/platforms.md says why each one.
add_library(coverbal_dep_sndfile INTERFACE)
add_library(coverbal_dep_samplerate INTERFACE)
add_library(coverbal_dep_lapack INTERFACE)
# OSC output of `coverbal stream` (cli/stream_output.h) and sound-device input (device/sound_input.h): liblo and PortAudio
# where the build has them (Debian: liblo-dev, portaudio19-dev). The cross builds link both built static from Debian's
# sources (scripts/platforms/deps.sh), but for PortAudio on macOS, of which they have only the header.
add_library(coverbal_dep_osc INTERFACE)
add_library(coverbal_dep_audio_device INTERFACE)
if(COVERBAL_PLATFORM)
  # The zig cross builds (cmake/toolchains/zig.cmake, scripts/build_platforms.sh): libsndfile (its codecs inside)
  # as the shared library of PyPI's soundfile wheel, libsamplerate built static from Debian's sources
  # (scripts/platforms/deps.sh), OpenBLAS from PyPI's scipy-openblas32, whose every symbol carries the prefix
  # scipy_ (learn/gp/linalg.cpp). Both shared libraries ship beside the module and the CLI.
  find_package(SndFile CONFIG REQUIRED)
  find_package(SampleRate CONFIG REQUIRED)
  target_link_libraries(coverbal_dep_sndfile INTERFACE SndFile::sndfile)
  target_link_libraries(coverbal_dep_samplerate INTERFACE SampleRate::samplerate)
  find_package(OpenBLAS CONFIG REQUIRED)
  target_link_libraries(coverbal_dep_lapack INTERFACE OpenBLAS::OpenBLAS)
  target_compile_definitions(coverbal_dep_lapack INTERFACE COVERBAL_BLAS_PREFIX=scipy_)
  find_package(liblo CONFIG)
  if(TARGET liblo::liblo_static)
    target_link_libraries(coverbal_dep_osc INTERFACE liblo::liblo_static)
    target_compile_definitions(coverbal_dep_osc INTERFACE COVERBAL_HAVE_LIBLO=1)
  else()
    message(STATUS "liblo not found in the dependencies: coverbal stream will have no OSC/VMC output")
  endif()
  # PortAudio (scripts/platforms/deps.sh): on Windows linked static (MME and WASAPI); on macOS only its header, the
  # library an artist installed (Homebrew's, MacPorts') being loaded on first use as on Linux (device/portaudio_api.h:
  # building it would need Apple's CoreAudio SDK, which is not here).
  find_library(COVERBAL_PORTAUDIO_STATIC NAMES portaudio_static)
  find_path(COVERBAL_PORTAUDIO_INCLUDE portaudio.h)
  if(WIN32 AND COVERBAL_PORTAUDIO_STATIC AND COVERBAL_PORTAUDIO_INCLUDE)
    target_link_libraries(coverbal_dep_audio_device INTERFACE "${COVERBAL_PORTAUDIO_STATIC}" winmm ole32 uuid)
    target_include_directories(coverbal_dep_audio_device INTERFACE "${COVERBAL_PORTAUDIO_INCLUDE}")
    target_compile_definitions(coverbal_dep_audio_device INTERFACE COVERBAL_HAVE_PORTAUDIO=1)
  elseif(APPLE AND COVERBAL_PORTAUDIO_INCLUDE)
    target_include_directories(coverbal_dep_audio_device INTERFACE "${COVERBAL_PORTAUDIO_INCLUDE}")
    target_compile_definitions(coverbal_dep_audio_device INTERFACE COVERBAL_HAVE_PORTAUDIO=1
                               COVERBAL_PORTAUDIO_DYNAMIC="libportaudio.2.dylib")
  else()
    message(STATUS "no PortAudio in the ${COVERBAL_PLATFORM} build: coverbal stream will have no sound-device input")
  endif()
  if(APPLE)
    # The install names are @rpath/libscipy_openblas.dylib and @rpath/libsndfile.1.dylib; both ship beside the
    # module (and the CLI), so the only run path is the binary's own folder, never this machine's build folder.
    set(CMAKE_BUILD_WITH_INSTALL_RPATH ON)
    set(CMAKE_INSTALL_RPATH "@loader_path")
  endif()
  set(FFTW_FOUND FALSE)
else()
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile)
  pkg_check_modules(SAMPLERATE REQUIRED IMPORTED_TARGET samplerate)
  pkg_check_modules(FFTW IMPORTED_TARGET fftw3)
  find_package(BLAS REQUIRED)
  find_package(LAPACK REQUIRED)
  target_link_libraries(coverbal_dep_sndfile INTERFACE PkgConfig::SNDFILE)
  target_link_libraries(coverbal_dep_samplerate INTERFACE PkgConfig::SAMPLERATE)
  target_link_libraries(coverbal_dep_lapack INTERFACE ${LAPACK_LIBRARIES} ${BLAS_LIBRARIES})
  pkg_check_modules(LIBLO IMPORTED_TARGET liblo)
  if(LIBLO_FOUND)
    target_link_libraries(coverbal_dep_osc INTERFACE PkgConfig::LIBLO)
    target_compile_definitions(coverbal_dep_osc INTERFACE COVERBAL_HAVE_LIBLO=1)
  else()
    message(STATUS "liblo not found: coverbal stream will have no OSC/VMC output (Debian: liblo-dev)")
  endif()
  # Only PortAudio's header: the library is loaded when a device is first asked for (device/portaudio_api.h), so the
  # module and the CLI load where it is not installed (an artist's machine) and say what to install when it is needed.
  pkg_check_modules(PORTAUDIO portaudio-2.0)
  if(PORTAUDIO_FOUND)
    target_include_directories(coverbal_dep_audio_device INTERFACE ${PORTAUDIO_INCLUDE_DIRS})
    target_link_libraries(coverbal_dep_audio_device INTERFACE ${CMAKE_DL_LIBS})
    target_compile_definitions(coverbal_dep_audio_device INTERFACE COVERBAL_HAVE_PORTAUDIO=1
                               COVERBAL_PORTAUDIO_DYNAMIC="libportaudio.so.2")
  else()
    message(STATUS "PortAudio not found: coverbal stream will have no sound-device input (Debian: portaudio19-dev)")
  endif()
endif()
if(COVERBAL_FFT STREQUAL "fftw" AND NOT FFTW_FOUND)
  message(FATAL_ERROR "COVERBAL_FFT=fftw needs FFTW 3 (Debian: libfftw3-dev), or configure with -DCOVERBAL_FFT=eigen")
endif()
find_package(Threads REQUIRED)

add_subdirectory(native)

if(COVERBAL_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(native/tests)
endif()
if(COVERBAL_BUILD_FUZZERS)
  add_subdirectory(native/fuzz)
endif()
if(COVERBAL_BUILD_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    add_subdirectory(native/bench)
  endif()
endif()

# CMake toolchain file for cross builds with zig (scripts/platforms/toolchain.sh writes the wrappers it uses):
#   cmake -S . -B build-win --toolchain cmake/toolchains/zig.cmake \
#         -DCOVERBAL_PLATFORM=windows-x64 -DCOVERBAL_PLATFORM_BIN=BUILD_DIR/platforms/bin
# COVERBAL_PLATFORM is one of windows-x64, macos-arm64, macos-x64; both settings may also come from environment
# variables of the same names. COVERBAL_PLATFORM_BIN defaults to build/platforms/bin of this checkout (the
# default build folder of toolchain.sh). Libraries, headers, CMake packages and pkg-config files are looked for
# only in the platform's deps prefix, BIN/../<platform>/deps (scripts/platforms/deps.sh fills it; override with
# COVERBAL_PLATFORM_DEPS), never in the host's /usr; programs are looked for on the host.
# Works with CMake 3.20 and later.
# SPDX-License-Identifier: GPL-3.0-or-later

# try_compile projects read this file again, without the cache: pass the settings on to them.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES COVERBAL_PLATFORM COVERBAL_PLATFORM_BIN COVERBAL_PLATFORM_DEPS)

foreach(_coverbal_var COVERBAL_PLATFORM COVERBAL_PLATFORM_BIN COVERBAL_PLATFORM_DEPS)
  if(NOT ${_coverbal_var} AND DEFINED ENV{${_coverbal_var}} AND NOT "$ENV{${_coverbal_var}}" STREQUAL "")
    set(${_coverbal_var} "$ENV{${_coverbal_var}}")
  endif()
endforeach()
if(NOT COVERBAL_PLATFORM)
  message(FATAL_ERROR "zig.cmake: set COVERBAL_PLATFORM (-D or environment) to windows-x64, macos-arm64 or macos-x64")
endif()
if(NOT COVERBAL_PLATFORM_BIN)
  get_filename_component(COVERBAL_PLATFORM_BIN "${CMAKE_CURRENT_LIST_DIR}/../../build/platforms/bin" ABSOLUTE)
endif()
get_filename_component(COVERBAL_PLATFORM_BIN "${COVERBAL_PLATFORM_BIN}" ABSOLUTE)
if(NOT COVERBAL_PLATFORM_DEPS)
  get_filename_component(COVERBAL_PLATFORM_DEPS "${COVERBAL_PLATFORM_BIN}/../${COVERBAL_PLATFORM}/deps" ABSOLUTE)
endif()
# Kept in the cache so that a re-run of CMake (and the build's own re-runs) need not be told again.
set(COVERBAL_PLATFORM "${COVERBAL_PLATFORM}" CACHE STRING "Target platform of the zig cross build")
set(COVERBAL_PLATFORM_BIN "${COVERBAL_PLATFORM_BIN}" CACHE PATH "Folder of the zig wrappers (toolchain.sh)")
set(COVERBAL_PLATFORM_DEPS "${COVERBAL_PLATFORM_DEPS}" CACHE PATH "Install prefix of the platform's dependencies")
# Programs CMake runs at build time (and ExternalProject sub-builds) see the same settings.
set(ENV{COVERBAL_PLATFORM} "${COVERBAL_PLATFORM}")
set(ENV{COVERBAL_PLATFORM_BIN} "${COVERBAL_PLATFORM_BIN}")
set(ENV{COVERBAL_PLATFORM_DEPS} "${COVERBAL_PLATFORM_DEPS}")

# CMAKE_SYSTEM_VERSION: Windows 10; Darwin 20 is macOS 11 (CMake's Darwin platform files enable -rpath only when
# they know the Darwin version, and a cross build has no uname to ask).
if(COVERBAL_PLATFORM STREQUAL "windows-x64")
  set(CMAKE_SYSTEM_NAME Windows)
  set(CMAKE_SYSTEM_VERSION 10.0)
  set(CMAKE_SYSTEM_PROCESSOR AMD64)  # what CMake itself reports on 64-bit Windows
elseif(COVERBAL_PLATFORM STREQUAL "macos-arm64")
  set(CMAKE_SYSTEM_NAME Darwin)
  set(CMAKE_SYSTEM_VERSION 20.1.0)
  set(CMAKE_SYSTEM_PROCESSOR arm64)  # what CMake reports on Apple silicon
elseif(COVERBAL_PLATFORM STREQUAL "macos-x64")
  set(CMAKE_SYSTEM_NAME Darwin)
  set(CMAKE_SYSTEM_VERSION 20.1.0)
  set(CMAKE_SYSTEM_PROCESSOR x86_64)
else()
  message(FATAL_ERROR "zig.cmake: unknown COVERBAL_PLATFORM '${COVERBAL_PLATFORM}' "
                      "(known: windows-x64, macos-arm64, macos-x64)")
endif()

set(_coverbal_tool "${COVERBAL_PLATFORM_BIN}/${COVERBAL_PLATFORM}")
if(NOT EXISTS "${_coverbal_tool}-cc" OR NOT EXISTS "${_coverbal_tool}-c++")
  message(FATAL_ERROR "zig.cmake: no ${_coverbal_tool}-cc / -c++ (run scripts/platforms/toolchain.sh BUILD_DIR "
                      "and pass -DCOVERBAL_PLATFORM_BIN=BUILD_DIR/platforms/bin)")
endif()
set(CMAKE_C_COMPILER "${_coverbal_tool}-cc")
set(CMAKE_CXX_COMPILER "${_coverbal_tool}-c++")
set(CMAKE_ASM_COMPILER "${_coverbal_tool}-cc")
set(CMAKE_AR "${_coverbal_tool}-ar" CACHE FILEPATH "Archiver (zig ar)")
set(CMAKE_RANLIB "${_coverbal_tool}-ranlib" CACHE FILEPATH "Ranlib (zig ranlib)")
# CMake asks for compiler-specific archivers when IPO is on; they are the same zig ar.
set(CMAKE_C_COMPILER_AR "${_coverbal_tool}-ar" CACHE FILEPATH "Archiver (zig ar)")
set(CMAKE_CXX_COMPILER_AR "${_coverbal_tool}-ar" CACHE FILEPATH "Archiver (zig ar)")
set(CMAKE_C_COMPILER_RANLIB "${_coverbal_tool}-ranlib" CACHE FILEPATH "Ranlib (zig ranlib)")
set(CMAKE_CXX_COMPILER_RANLIB "${_coverbal_tool}-ranlib" CACHE FILEPATH "Ranlib (zig ranlib)")

if(CMAKE_SYSTEM_NAME STREQUAL "Windows")
  if(EXISTS "${_coverbal_tool}-rc")
    set(CMAKE_RC_COMPILER "${_coverbal_tool}-rc")
  endif()
  if(EXISTS "${_coverbal_tool}-dlltool")
    set(CMAKE_DLLTOOL "${_coverbal_tool}-dlltool" CACHE FILEPATH "dlltool (zig dlltool)")
  endif()
  # Lets ctest, gtest_discover_tests and try_run run the programs under Wine where it is installed.
  if(EXISTS "${_coverbal_tool}-run" AND NOT DEFINED CMAKE_CROSSCOMPILING_EMULATOR)
    if(EXISTS "/usr/lib/wine/wine64" OR EXISTS "/usr/lib/wine/wine" OR EXISTS "/usr/bin/wine"
       OR EXISTS "/usr/bin/wine64")
      set(CMAKE_CROSSCOMPILING_EMULATOR "${_coverbal_tool}-run")
    endif()
  endif()
else()
  # zig's target (scripts/platforms/toolchain.sh) already says macOS 11.0; CMake adds -mmacosx-version-min too.
  set(CMAKE_OSX_DEPLOYMENT_TARGET "11.0" CACHE STRING "Minimum macOS version")
  # zig brings its own macOS libc headers and stubs: no SDK, no -isysroot, no -arch.
  set(CMAKE_OSX_SYSROOT "" CACHE PATH "macOS SDK (none: zig's own)")
  set(CMAKE_OSX_ARCHITECTURES "" CACHE STRING "macOS architectures (one, from zig's target)")
  # CMake 3.21-3.2x enable -rpath only when the host's sw_vers says macOS 10.5 or later: there is no sw_vers
  # here, and CMakeGenericSystem clears what a toolchain file sets, so a rule override file sets it later.
  foreach(_coverbal_lang C CXX)
    if(NOT DEFINED CMAKE_USER_MAKE_RULES_OVERRIDE_${_coverbal_lang})
      set(CMAKE_USER_MAKE_RULES_OVERRIDE_${_coverbal_lang} "${CMAKE_CURRENT_LIST_DIR}/zig-darwin-rules.cmake")
    endif()
  endforeach()
  unset(_coverbal_lang)
  foreach(_coverbal_prog install_name_tool otool lipo)
    find_program(_coverbal_found NAMES llvm-${_coverbal_prog} llvm-${_coverbal_prog}-19 llvm-${_coverbal_prog}-18
                 llvm-${_coverbal_prog}-17 llvm-${_coverbal_prog}-16 llvm-${_coverbal_prog}-15
                 llvm-${_coverbal_prog}-14 NO_CACHE)
    if(_coverbal_found)
      string(TOUPPER "${_coverbal_prog}" _coverbal_upper)
      set(CMAKE_${_coverbal_upper} "${_coverbal_found}" CACHE FILEPATH "${_coverbal_prog} (LLVM's)")
    endif()
    unset(_coverbal_found)
  endforeach()
endif()

# Only the deps prefix: the host's libraries and headers are for the host.
set(CMAKE_FIND_ROOT_PATH "${COVERBAL_PLATFORM_DEPS}")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
set(CMAKE_FIND_USE_PACKAGE_REGISTRY FALSE)
set(CMAKE_FIND_USE_SYSTEM_PACKAGE_REGISTRY FALSE)
if(NOT DEFINED CMAKE_PREFIX_PATH)
  set(CMAKE_PREFIX_PATH "${COVERBAL_PLATFORM_DEPS}")
endif()

# pkg-config (FindPkgConfig) reads only the deps' .pc files; they hold absolute paths into the prefix.
set(ENV{PKG_CONFIG_LIBDIR} "${COVERBAL_PLATFORM_DEPS}/lib/pkgconfig:${COVERBAL_PLATFORM_DEPS}/share/pkgconfig")
set(ENV{PKG_CONFIG_PATH} "")
set(ENV{PKG_CONFIG_SYSROOT_DIR} "")

unset(_coverbal_tool)
unset(_coverbal_var)

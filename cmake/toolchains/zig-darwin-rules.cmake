# Included by CMake after its Darwin platform files (cmake/toolchains/zig.cmake names it as the C and C++ rule
# override for the macOS targets). CMake 3.21 to 3.2x turn on -rpath for macOS only when the host's sw_vers says
# macOS 10.5 or later; a Linux host has no sw_vers, and without the flag CMake refuses @rpath libraries such as
# OpenBLAS's libscipy_openblas.dylib. zig's Mach-O linker takes -rpath.
# SPDX-License-Identifier: GPL-3.0-or-later
if(NOT CMAKE_SHARED_LIBRARY_RUNTIME_C_FLAG)
  set(CMAKE_SHARED_LIBRARY_RUNTIME_C_FLAG "-Wl,-rpath,")
endif()
if(NOT CMAKE_SHARED_LIBRARY_RUNTIME_CXX_FLAG)
  set(CMAKE_SHARED_LIBRARY_RUNTIME_CXX_FLAG "-Wl,-rpath,")
endif()

# A small project that checks a platform's deps prefix (scripts/platforms/deps.sh) with the zig toolchain file:
# a program and a GoogleTest binary that use libsndfile (FLAC, Ogg Vorbis and Opus, MP3 through libmpg123 and
# libmp3lame), libsamplerate, OpenBLAS (scipy_ names), Eigen, nlohmann_json, std::thread and std::filesystem,
# linked statically but for libsndfile, OpenBLAS and the system's libraries.
# scripts/platforms/smoke.sh configures, builds and runs it.
# SPDX-License-Identifier: GPL-3.0-or-later
cmake_minimum_required(VERSION 3.20)
project(coverbal_platform_smoke LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

find_package(SndFile 1.1 CONFIG REQUIRED)
find_package(SampleRate 0.2 CONFIG REQUIRED)
find_package(GTest 1.12 CONFIG REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 CONFIG REQUIRED)
find_package(OpenBLAS CONFIG REQUIRED)
find_package(Threads REQUIRED)
foreach(dep SndFile SampleRate GTest Eigen3 nlohmann_json OpenBLAS)
  message(STATUS "smoke: ${dep} ${${dep}_VERSION} from ${${dep}_DIR}")
endforeach()

add_library(smoke_core STATIC smoke_core.cpp)
target_link_libraries(smoke_core PUBLIC SndFile::sndfile SampleRate::samplerate Eigen3::Eigen
                      nlohmann_json::nlohmann_json OpenBLAS::OpenBLAS Threads::Threads)
add_executable(smoke smoke_main.cpp)
target_link_libraries(smoke PRIVATE smoke_core)
add_executable(smoke_test smoke_test.cpp)
target_link_libraries(smoke_test PRIVATE smoke_core GTest::gtest_main)

foreach(exe smoke smoke_test)
  # The shared libsndfile and OpenBLAS beside the program: DLLs for Windows, dylibs (install names @rpath/...)
  # for macOS.
  add_custom_command(TARGET ${exe} POST_BUILD
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different "${SndFile_RUNTIME}" "${OpenBLAS_RUNTIME}"
                             "$<TARGET_FILE_DIR:${exe}>")
  if(APPLE)
    set_target_properties(${exe} PROPERTIES BUILD_WITH_INSTALL_RPATH ON INSTALL_RPATH "@loader_path")
  endif()
endforeach()

enable_testing()
# With the toolchain's emulator (Wine) set, ctest runs the Windows programs through it.
add_test(NAME smoke COMMAND smoke ${SMOKE_AUDIO})
add_test(NAME smoke_test COMMAND smoke_test)
set_tests_properties(smoke_test PROPERTIES ENVIRONMENT "SMOKE_AUDIO=${SMOKE_AUDIO}")

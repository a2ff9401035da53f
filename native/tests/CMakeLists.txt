# One GoogleTest executable per component: test_<concern>_<component>.cpp links coverbal_<concern>
# (test_optim_* -> coverbal_optim, test_model_* -> coverbal_model, test_cli_* -> the tool's commands, ...), so a
# component builds and tests alone.
include(GoogleTest)
# Cross builds list their tests when ctest runs them (under CMAKE_CROSSCOMPILING_EMULATOR: Wine), not at build
# time, so that building for a platform this machine cannot run still works.
if(CMAKE_CROSSCOMPILING)
  set(_discovery PRE_TEST)
else()
  set(_discovery POST_BUILD)
endif()
get_filename_component(shared_data "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)
file(GLOB test_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${test_srcs})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "^test_([a-z]+)_.*$" "\\1" concern ${name})
  if(NOT TARGET coverbal_${concern})
    message(FATAL_ERROR "${name}.cpp: no library coverbal_${concern} (name tests test_<concern>_<component>.cpp)")
  endif()
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE coverbal_${concern} GTest::gtest GTest::gtest_main)
  # The same test data on every compiler: no fused multiply-adds (native/tests/portable_random.h). A test's own code
  # (checks, oracles, fixtures) is built at -O1 in a Release build: the code under test is the core's libraries,
  # built as released (IEEE results are the same at every level without -ffast-math). Here the tests then compiled
  # in 93-103 s instead of 138 s and ran in 36-38 s instead of 29 s (the synthetic fixtures of test_model_pipeline).
  target_compile_options(${name} PRIVATE -ffp-contract=off $<$<CONFIG:Release>:-O1>)
  set_target_properties(${name} PROPERTIES COVERBAL_NO_FUZZ_COVERAGE ON)
  target_compile_definitions(${name} PRIVATE COVERBAL_SHARED_DATA_DIR="${shared_data}"
                             COVERBAL_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
                             COVERBAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}" COVERBAL_EXPECTED_FFT="${COVERBAL_FFT}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 DISCOVERY_MODE ${_discovery}
                       PROPERTIES ENVIRONMENT "COVERBAL_SHARED_DATA=${shared_data}")
endforeach()

# The FFT test once more against the implementation the build did not choose (native/audio/dsp.h), where this
# machine has it: both backends meet the same direct-DFT oracle.
if(COVERBAL_FFT STREQUAL "fftw")
  set(_other_fft eigen)
else()
  set(_other_fft fftw)
endif()
if(_other_fft STREQUAL "eigen" OR FFTW_FOUND)
  add_executable(test_audio_fft_${_other_fft} test_audio_fft.cpp ${PROJECT_SOURCE_DIR}/native/audio/fft_${_other_fft}.cpp)
  target_include_directories(test_audio_fft_${_other_fft} PRIVATE ${PROJECT_SOURCE_DIR}/native)
  target_link_libraries(test_audio_fft_${_other_fft} PRIVATE coverbal_options Eigen3::Eigen GTest::gtest GTest::gtest_main)
  target_compile_definitions(test_audio_fft_${_other_fft} PRIVATE COVERBAL_EXPECTED_FFT="${_other_fft}")
  target_compile_options(test_audio_fft_${_other_fft} PRIVATE -ffp-contract=off)
  if(_other_fft STREQUAL "fftw")
    target_link_libraries(test_audio_fft_${_other_fft} PRIVATE PkgConfig::FFTW)
  endif()
  gtest_discover_tests(test_audio_fft_${_other_fft} TEST_PREFIX "${_other_fft}." DISCOVERY_TIMEOUT 60
                       DISCOVERY_MODE ${_discovery})
endif()

# The fuzz targets' saved findings and seeds replay as tests in every build (native/fuzz/replay_main.cpp).
# LeakSanitizer matches the suppressions of native/fuzz/lsan.supp by function name, which needs llvm-symbolizer
# (without it every known system-library leak is reported): the one of this clang, else any on PATH.
set(_replay_env "LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/native/fuzz/lsan.supp:print_suppressions=0")
if(COVERBAL_SANITIZE)
  string(REGEX MATCH "^[0-9]+" _cc_major "${CMAKE_CXX_COMPILER_VERSION}")
  find_program(COVERBAL_LLVM_SYMBOLIZER NAMES llvm-symbolizer-${_cc_major} llvm-symbolizer
               HINTS /usr/lib/llvm-${_cc_major}/bin)
  if(COVERBAL_LLVM_SYMBOLIZER)
    list(APPEND _replay_env "ASAN_SYMBOLIZER_PATH=${COVERBAL_LLVM_SYMBOLIZER}")
  else()
    message(WARNING "no llvm-symbolizer: the leak suppressions of native/fuzz/lsan.supp cannot apply under "
                    "ASan (apt-get install llvm-${_cc_major}; scripts/fuzz.sh installs it)")
  endif()
endif()
foreach(target bvh audio model labels)
  add_executable(replay_${target} ${PROJECT_SOURCE_DIR}/native/fuzz/fuzz_${target}.cpp
                 ${PROJECT_SOURCE_DIR}/native/fuzz/replay_main.cpp)
  target_include_directories(replay_${target} PRIVATE ${PROJECT_SOURCE_DIR}/native/fuzz)
  target_link_libraries(replay_${target} PRIVATE coverbal_cli)
  add_test(NAME fuzz_regressions.${target}
           COMMAND replay_${target} ${PROJECT_SOURCE_DIR}/native/fuzz/regressions/${target}
                   ${PROJECT_SOURCE_DIR}/native/fuzz/seeds/${target})
  set_tests_properties(fuzz_regressions.${target} PROPERTIES ENVIRONMENT "${_replay_env}")
endforeach()

# One static library per concern; each globs its own folder so concerns evolve independently.
# coverbal_core bundles them for the CLI and the Python module.
function(coverbal_concern name dir)
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  # Of the FFT implementations audio/fft_<name>.cpp only the chosen one (COVERBAL_FFT).
  if(srcs MATCHES "/audio/fft_")
    list(FILTER srcs EXCLUDE REGEX "/audio/fft_[a-z]+\\.cpp$")
    list(APPEND srcs ${CMAKE_CURRENT_SOURCE_DIR}/audio/fft_${COVERBAL_FFT}.cpp)
  endif()
  if(srcs)
    add_library(coverbal_${name} STATIC ${srcs})
  else()
    add_library(coverbal_${name} INTERFACE)
  endif()
  get_target_property(kind coverbal_${name} TYPE)
  if(kind STREQUAL "INTERFACE_LIBRARY")
    set(scope INTERFACE)
  else()
    set(scope PUBLIC)
  endif()
  target_include_directories(coverbal_${name} ${scope} ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(coverbal_${name} ${scope} coverbal_options Eigen3::Eigen ${ARGN})
endfunction()

# Eigen delegates large dense products and factorisations to OpenBLAS/LAPACK where it wins (GP work is O(N^3)).
coverbal_concern(common common Threads::Threads)
target_compile_definitions(coverbal_common PUBLIC COVERBAL_VERSION="${PROJECT_VERSION}")
coverbal_concern(motion motion coverbal_common)
set(_fft_lib "")
if(COVERBAL_FFT STREQUAL "fftw")
  set(_fft_lib PkgConfig::FFTW)
endif()
coverbal_concern(audio audio coverbal_common coverbal_dep_sndfile coverbal_dep_samplerate ${_fft_lib})
coverbal_concern(optim learn/optim coverbal_common)
coverbal_concern(crf crf coverbal_optim)
coverbal_concern(gp learn/gp coverbal_optim coverbal_dep_lapack)
coverbal_concern(synth synth coverbal_gp coverbal_motion)
find_package(nlohmann_json 3 REQUIRED)
coverbal_concern(model model coverbal_synth coverbal_crf coverbal_audio coverbal_motion
                 nlohmann_json::nlohmann_json)
coverbal_concern(stream stream coverbal_model)
coverbal_concern(device device coverbal_common coverbal_dep_audio_device)

add_library(coverbal_core INTERFACE)
target_link_libraries(coverbal_core INTERFACE coverbal_device coverbal_stream coverbal_model coverbal_synth coverbal_gp coverbal_crf
                      coverbal_audio coverbal_motion coverbal_optim coverbal_common)

# The coverbal tool: a library of commands (objects, so every command's static registration is linked) and a
# thin main. The plot scripts of scripts/plots/ are embedded at build time (cli/plot.h).
file(GLOB cli_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
list(REMOVE_ITEM cli_srcs ${CMAKE_CURRENT_SOURCE_DIR}/cli/main.cpp)
set(plots_dir ${PROJECT_SOURCE_DIR}/scripts/plots)
file(READ ${plots_dir}/features.py COVERBAL_FEATURES_PLOT)
file(READ ${plots_dir}/manifold.py COVERBAL_MANIFOLD_PLOT)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${plots_dir}/features.py ${plots_dir}/manifold.py)
configure_file(cli/embedded_plots.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/cli/embedded_plots.h @ONLY)
add_library(coverbal_cli OBJECT ${cli_srcs})
target_include_directories(coverbal_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(coverbal_cli PUBLIC coverbal_core coverbal_dep_osc)
if(WIN32)
  target_link_libraries(coverbal_cli PUBLIC winmm)  # timeBeginPeriod: paced output (cli/thread_priority.h)
endif()
# A build for this machine knows its own source tree (coverbal bake finds the add-on's driver there) and the Python
# that draws --plot: COVERBAL_PLOT_PYTHON if given, else the first of the distribution's python3 and python3 on
# PATH that has numpy and matplotlib (PATH's python3 may be a venv or pyenv without them). A build for another
# platform (COVERBAL_PLATFORM) bakes in no path of this machine: it finds the add-on installed in Blender and
# draws with python3 (python on Windows) on PATH, or COVERBAL_PYTHON.
if(NOT COVERBAL_PLATFORM)
  target_compile_definitions(coverbal_cli PRIVATE COVERBAL_BUILD_ADDON_DIR="${PROJECT_SOURCE_DIR}/addon" COVERBAL_BUILD_MODULE_DIR="${CMAKE_CURRENT_BINARY_DIR}")  # coverbal bake
  if(NOT COVERBAL_PLOT_PYTHON)
    find_program(_coverbal_path_python3 NAMES python3 NO_CACHE)
    foreach(_py /usr/bin/python3 ${_coverbal_path_python3})
      if(EXISTS "${_py}")
        execute_process(COMMAND "${_py}" -c "import numpy, matplotlib" RESULT_VARIABLE _rc OUTPUT_QUIET ERROR_QUIET)
        if(_rc EQUAL 0)
          set(COVERBAL_PLOT_PYTHON "${_py}" CACHE FILEPATH "Python with numpy and matplotlib for coverbal --plot")
          break()
        endif()
      endif()
    endforeach()
  endif()
  if(COVERBAL_PLOT_PYTHON)
    target_compile_definitions(coverbal_cli PRIVATE COVERBAL_PLOT_PYTHON="${COVERBAL_PLOT_PYTHON}")
  else()
    message(STATUS "no Python with numpy and matplotlib found: coverbal --plot will use python3 on PATH")
  endif()
endif()
add_executable(coverbal cli/main.cpp)
target_link_libraries(coverbal PRIVATE coverbal_cli)

if(COVERBAL_BUILD_PYTHON)
  file(GLOB python_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/*.cpp)
  include(python/pythons.cmake)
endif()

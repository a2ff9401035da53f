# SPDX-License-Identifier: GPL-3.0-or-later
# One _coverbal module per Python the supported Blenders embed (native/python/blender_pythons.txt), all in
# ${CMAKE_CURRENT_BINARY_DIR}: _coverbal.cpython-311-x86_64-linux-gnu.so, _coverbal.cpython-313-...so. Python's
# import picks the one of its own ABI. The core libraries are compiled once; only the bindings per Python.
#
# Building a module needs that Python's headers, not its interpreter. For each version X.Y, in this order:
#   COVERBAL_PYTHON_X_Y     an interpreter given by the caller (cache variable), must have its headers
#   pythonX.Y               /usr/bin first (the distribution's), then PATH, a pyenv installation ($PYENV_ROOT,
#                           ~/.pyenv), /usr/local/bin
#   <build>/python-headers/X.Y   headers extracted from Debian's libpythonX.Y-dev (scripts/python_headers.sh)
# A version found nowhere is skipped with a warning naming the fix (the zip then lacks it: build_addon.sh says so).
# pybind11 (header-only, used without its Python discovery: PYBIND11_NOPYTHON) must be 2.12 or newer: older ones
# support neither Python 3.13 nor NumPy 2 (Blender 5.x ships NumPy 2; pybind11 2.10's array code crashes on
# it). Debian 13's pybind11-dev (2.13) is; Debian 12's (2.10) is not, so there scripts/python_build_deps.sh
# unpacks the PyPI pybind11 of the same version as Debian 13's into <build>/pybind11, found here as a hint.

file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/python/blender_pythons.txt _rows REGEX "^[0-9]")
set(COVERBAL_PYTHON_VERSIONS "")
foreach(_row IN LISTS _rows)
  if(_row MATCHES "^[^ \t]+[ \t]+([0-9]+\\.[0-9]+)")
    list(APPEND COVERBAL_PYTHON_VERSIONS ${CMAKE_MATCH_1})
  endif()
endforeach()
list(REMOVE_DUPLICATES COVERBAL_PYTHON_VERSIONS)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/blender_pythons.txt)

set(_multiarch "${CMAKE_LIBRARY_ARCHITECTURE}")
if(NOT _multiarch)
  set(_multiarch "${CMAKE_SYSTEM_PROCESSOR}-linux-gnu")
endif()

# _coverbal_probe(<interpreter> <version> <out_include> <out_suffix>): the interpreter's include folder and
# extension suffix if it is Python <version> with Python.h installed, else empty.
function(_coverbal_probe exe version out_inc out_suffix)
  set(${out_inc} "" PARENT_SCOPE)
  execute_process(COMMAND ${exe} -c
    "import sys, sysconfig, os; v = '%d.%d' % sys.version_info[:2]; i = sysconfig.get_paths()['include']; print(v); print(i); print(sysconfig.get_config_var('EXT_SUFFIX')); print(os.path.exists(os.path.join(i, 'Python.h')))"
    OUTPUT_VARIABLE _out RESULT_VARIABLE _rc ERROR_QUIET OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT _rc EQUAL 0)
    return()
  endif()
  string(REPLACE "\n" ";" _lines "${_out}")
  list(LENGTH _lines _n)
  if(NOT _n EQUAL 4)
    return()
  endif()
  list(GET _lines 0 _v)
  list(GET _lines 1 _inc)
  list(GET _lines 2 _suffix)
  list(GET _lines 3 _has)
  if(_v STREQUAL version AND _has STREQUAL "True")
    set(${out_inc} "${_inc}" PARENT_SCOPE)
    set(${out_suffix} "${_suffix}" PARENT_SCOPE)
  endif()
endfunction()

set(COVERBAL_PYTHON_MODULES "")
set(COVERBAL_PYTHONS_BUILT "")
set(COVERBAL_PYTHONS_MISSING "")
if(COVERBAL_PLATFORM)
  # The zig cross builds (scripts/build_platforms.sh, cmake/toolchains/zig.cmake): the headers, and on Windows the import library of pythonXY.dll,
  # that scripts/platforms/python_dev.sh prepared in COVERBAL_PYTHON_DEV/X.Y; the module's name is the one that
  # platform's Python imports.
  set(COVERBAL_PYTHON_DEV "" CACHE PATH "Per-version Python headers for the target platform (python_dev.sh)")
  foreach(_v IN LISTS COVERBAL_PYTHON_VERSIONS)
    string(REPLACE "." "" _vn ${_v})
    set(_dev "${COVERBAL_PYTHON_DEV}/${_v}")
    if(NOT EXISTS "${_dev}/include/Python.h" OR NOT EXISTS "${_dev}/include/pyconfig.h")
      message(WARNING "No Python ${_v} headers for ${CMAKE_SYSTEM_NAME} in '${_dev}': its _coverbal module is not "
        "built. Fix: scripts/platforms/python_dev.sh PLATFORM ${_v} BUILD_DIR, then -DCOVERBAL_PYTHON_DEV=...")
      list(APPEND COVERBAL_PYTHONS_MISSING ${_v})
      continue()
    endif()
    if(CMAKE_SYSTEM_NAME STREQUAL "Windows")
      set(_suffix_${_vn} ".cp${_vn}-win_amd64.pyd")
      set(_link_${_vn} "${_dev}/libpython${_vn}.dll.a")
      if(NOT EXISTS "${_link_${_vn}}")
        message(WARNING "No import library ${_link_${_vn}}: the Python ${_v} module is not built")
        list(APPEND COVERBAL_PYTHONS_MISSING ${_v})
        continue()
      endif()
    else()
      set(_suffix_${_vn} ".cpython-${_vn}-darwin.so")
      set(_link_${_vn} "-Wl,-undefined,dynamic_lookup")
    endif()
    message(STATUS "_coverbal for Python ${_v} on ${CMAKE_SYSTEM_NAME}: ${_dev} (${_suffix_${_vn}})")
    list(APPEND COVERBAL_PYTHONS_BUILT ${_v})
    set(_python_${_vn} "${_dev}/include")
  endforeach()
else()
  foreach(_v IN LISTS COVERBAL_PYTHON_VERSIONS)
    string(REPLACE "." "_" _vu ${_v})
    string(REPLACE "." "" _vn ${_v})
    set(COVERBAL_PYTHON_${_vu} "" CACHE FILEPATH "Python ${_v} interpreter with headers (empty: discovered)")
    set(_candidates "")
    if(COVERBAL_PYTHON_${_vu})
      list(APPEND _candidates "${COVERBAL_PYTHON_${_vu}}")
    endif()
    list(APPEND _candidates /usr/bin/python${_v})  # the distribution's own first (Debian's Blender uses it)
    find_program(_on_path python${_v} NO_CACHE)
    if(_on_path)
      list(APPEND _candidates ${_on_path})
    endif()
    set(_pyenv_roots "$ENV{PYENV_ROOT}")
    if(DEFINED ENV{HOME})
      list(APPEND _pyenv_roots "$ENV{HOME}/.pyenv")
    endif()
    foreach(_root IN LISTS _pyenv_roots)
      if(_root)
        file(GLOB _found LIST_DIRECTORIES false "${_root}/versions/${_v}*/bin/python${_v}")
        list(SORT _found COMPARE NATURAL ORDER DESCENDING)
        list(APPEND _candidates ${_found})
      endif()
    endforeach()
    list(APPEND _candidates /usr/local/bin/python${_v})
    set(_inc "")
    set(_extra_inc "")
    set(_from "")
    foreach(_exe IN LISTS _candidates)
      if(EXISTS "${_exe}")
        _coverbal_probe("${_exe}" ${_v} _inc _suffix)
        if(_inc)
          set(_from "${_exe}")
          break()
        endif()
      endif()
    endforeach()
    set(_headers "${CMAKE_BINARY_DIR}/python-headers/${_v}")
    if(NOT _inc AND EXISTS "${_headers}/usr/include/python${_v}/Python.h")
      # Debian's layout: pyconfig.h under the multiarch folder, included as <${_multiarch}/python${_v}/pyconfig.h>.
      set(_inc "${_headers}/usr/include/python${_v}")
      set(_extra_inc "${_headers}/usr/include")
      set(_suffix ".cpython-${_vn}-${_multiarch}.so")
      set(_from "headers in ${_headers}")
    endif()
    if(NOT _inc)
      message(WARNING "No Python ${_v} with headers found: the _coverbal module for the Blenders embedding Python "
        "${_v} is not built. Fix: install Python ${_v} with its headers (Debian: python${_v}-dev where the release "
        "has it; or pyenv), or pass -DCOVERBAL_PYTHON_${_vu}=/path/to/python${_v}, or extract Debian's headers "
        "with scripts/python_headers.sh ${_v} ${CMAKE_BINARY_DIR} (scripts/setup.sh does that).")
      list(APPEND COVERBAL_PYTHONS_MISSING ${_v})
      continue()
    endif()
    message(STATUS "_coverbal for Python ${_v}: ${_from} (${_suffix})")
    list(APPEND COVERBAL_PYTHONS_BUILT ${_v})
    set(_python_${_vn} "${_inc};${_extra_inc}")
    set(_suffix_${_vn} "${_suffix}")
  endforeach()
endif()

set(PYBIND11_NOPYTHON ON)
find_package(pybind11 2.12 CONFIG QUIET HINTS ${CMAKE_BINARY_DIR}/pybind11/pybind11/share/cmake/pybind11)
if(NOT pybind11_FOUND)
  message(WARNING "No pybind11 2.12 or newer (Debian 12's pybind11-dev is 2.10, which crashes on NumPy 2 and "
    "Python 3.13): no _coverbal module is built. Fix: scripts/python_build_deps.sh ${CMAKE_BINARY_DIR} "
    "(scripts/setup.sh runs it), then configure again.")
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/python_modules.txt
    "built \nmissing ${COVERBAL_PYTHONS_MISSING}\npybind11 missing\n")
  add_custom_target(_coverbal ALL COMMAND ${CMAKE_COMMAND} -E echo "no pybind11 >= 2.12: no _coverbal module")
  return()
endif()
message(STATUS "pybind11 ${pybind11_VERSION}: ${pybind11_DIR}")

foreach(_v IN LISTS COVERBAL_PYTHONS_BUILT)
  string(REPLACE "." "" _vn ${_v})
  set(_target _coverbal_py${_vn})
  # A macOS module is linked as a dylib, not a bundle: zig's Mach-O linker crashes on -bundle (0.17.1), and
  # Python's dlopen takes either.
  if(COVERBAL_PLATFORM AND APPLE)
    add_library(${_target} SHARED ${python_srcs})
  else()
    add_library(${_target} MODULE ${python_srcs})
  endif()
  target_include_directories(${_target} SYSTEM PRIVATE ${_python_${_vn}})
  target_link_libraries(${_target} PRIVATE coverbal_core pybind11::headers)
  if(COVERBAL_PLATFORM)
    target_link_libraries(${_target} PRIVATE ${_link_${_vn}})
  endif()
  # No link-time optimisation (pybind11::lto): the bindings are glue around the core's static libraries, which are
  # built without it, and its serial link took longer than compiling them (both modules: 129 -> 105 s here).
  # With Clang (the zig cross builds) pybind11's and Eigen's headers are compiled once per module: the bindings took
  # 126 s of CPU per Windows module, 94 s with them precompiled. GCC gained nothing (both Linux modules 105 -> 111 s).
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    target_precompile_headers(${_target} PRIVATE <pybind11/eigen.h> <pybind11/functional.h> <pybind11/numpy.h>
                              <pybind11/pybind11.h> <pybind11/stl.h> <Eigen/Dense>)
  endif()
  set_target_properties(${_target} PROPERTIES PREFIX "" OUTPUT_NAME _coverbal SUFFIX "${_suffix_${_vn}}"
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  list(APPEND COVERBAL_PYTHON_MODULES ${_target})
endforeach()

# `_coverbal`: every module (scripts/build_addon.sh builds this target), and the type stub beside them
# (editors and type checkers look there).
add_custom_target(_coverbal ALL
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/python/_coverbal.pyi
          ${CMAKE_CURRENT_BINARY_DIR}/_coverbal.pyi
  COMMAND ${CMAKE_COMMAND} -E echo "Python versions of the _coverbal modules: ${COVERBAL_PYTHONS_BUILT}"
  VERBATIM)
if(COVERBAL_PYTHON_MODULES)
  add_dependencies(_coverbal ${COVERBAL_PYTHON_MODULES})
endif()
# What was built and what is missing, for scripts/build_addon.sh.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/python_modules.txt
  "built ${COVERBAL_PYTHONS_BUILT}\nmissing ${COVERBAL_PYTHONS_MISSING}\n")

#!/usr/bin/env bash
# Runs every test: installs missing Debian packages, builds (Release + ASan/UBSan), then
#   1. C++ unit tests (GoogleTest via CTest) under AddressSanitizer/UndefinedBehaviorSanitizer (clang; the build
#      the fuzzers use too),
#   2. the same unit tests in the Release build,
#   3. Python tests of the _coverbal module and of scripts/ (pytest, in build/venv-tools: scripts/tools_venv.sh),
#   4. Blender tests, each file in its own `blender --background` (fails on any Python traceback), then the same
#      files on PyPI's bpy 4.2, 4.5, 5.2 and 5.3 (blender_tests/bpy_matrix.py; 5.0 for time: COVERBAL_BPY_RELEASES;
#      COVERBAL_SKIP_BPY=1 skips them),
#   5. the Windows x64 and macOS arm64 builds (scripts/build_platforms.sh, zig; macOS x64 is left out for time; built
#      in the background while stages 3 and 4 run, log in build/platforms.log): the Windows unit tests and coverbal.exe under Wine, every binary's imports, the modules' load under Wine, the
#      extension zips (scripts/tests/test_platforms.py; COVERBAL_SKIP_PLATFORMS=1 skips them),
#   6. the libFuzzer targets (bvh, audio, model, labels), ${COVERBAL_FUZZ_SECONDS:-15} s each (scripts/fuzz.sh; 15 s
#      since the live stream's tests joined, to keep the command within 45 min).
# Usage: scripts/test.sh            (CI and newcomers)
#        COVERBAL_SKIP_ASAN=1 COVERBAL_FUZZ_SECONDS=0 scripts/test.sh    (faster local loop: no ASan, no fuzzing)
# SPDX-License-Identifier: GPL-3.0-or-later
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
jobs=$(nproc)

COVERBAL_TEST_PACKAGES=1 "$root/scripts/setup.sh" "$root/build" || exit 1
setup_seconds=$SECONDS

failed_stages=()
passed_stages=0
timings=()
stage() {  # stage NAME CMD...
  local name="$1" start=$SECONDS; shift
  echo "=== $name"
  if "$@"; then passed_stages=$((passed_stages + 1)); else failed_stages+=("$name"); fi
  timings+=("$(printf '%5d s  %s' $((SECONDS - start)) "$name")")
}

if [[ "${COVERBAL_SKIP_ASAN:-0}" != 1 ]]; then
  # One clang build (ASan/UBSan, libFuzzer coverage) serves the sanitized unit tests and the fuzzers of stage 5.
  export COVERBAL_FUZZ_BUILD="$root/build-asan" COVERBAL_FUZZ_WITH_TESTS=1
  stage "build (clang, ASan/UBSan, with the fuzzers)" "$root/scripts/fuzz.sh" --build-only
  stage "C++ unit tests (ASan/UBSan)" env ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest --test-dir "$root/build-asan" --output-on-failure -j "$jobs"
fi
stage "C++ unit tests (Release)" ctest --test-dir "$root/build" --output-on-failure -j "$jobs"

# The Windows and macOS builds (stage 5) start now, in the background at a lower priority (nice 10): the Python and
# Blender stages keep both cores busy much of the time (two Blender test files at once) and the builds take what is
# left (a fresh clone's command took 49 min with
# the stages one after another). Their output goes to build/platforms.log; stage 5 waits for them, then tests what
# they built.
platform_builds_pid=""
if [[ "${COVERBAL_SKIP_PLATFORMS:-0}" != 1 ]]; then
  platform_builds() {
    local start=$SECONDS
    # The unit tests run for Windows only (under Wine; nothing here runs macOS code), so macOS builds without them;
    # macOS x64 is left out for time (arm64's code for another processor; scripts/build_platforms.sh builds all three).
    nice -n 10 "$root/scripts/build_platforms.sh" --build-dir "$root/build" windows-x64 || return 1
    nice -n 10 "$root/scripts/build_platforms.sh" --build-dir "$root/build" --no-tests macos-arm64 || return 1
    echo "platform builds: $((SECONDS - start)) s"
  }
  # In a process group of its own (job control on for the start), so that stopping the command (Ctrl-C, a kill, or
  # a stage failing before the builds are waited for) ends every process of the builds: a background job of a script
  # ignores SIGINT.
  set -m
  platform_builds > "$root/build/platforms.log" 2>&1 &
  platform_builds_pid=$!
  set +m
  stop_platform_builds() {
    [[ -n "$platform_builds_pid" ]] && kill -TERM -- "-$platform_builds_pid" 2>/dev/null
    platform_builds_pid=""
  }
  trap stop_platform_builds EXIT
  trap 'exit 130' INT
  trap 'exit 143' TERM
fi

module_dir="$root/build/native"
export COVERBAL_MODULE_DIR="$module_dir"
export COVERBAL_SHARED_DATA="${COVERBAL_SHARED_DATA:-$(cd "$root/.." && pwd)/shared/data}"
py_tests() {
  local python
  python="$("$root/scripts/tools_venv.sh" "$root/build")" || return 1
  PYTHONPATH="$module_dir:$root/addon${PYTHONPATH:+:$PYTHONPATH}" "$python" -m pytest -q -p no:cacheprovider \
    "$root/native/python/tests" "$root/scripts/tests"
}
stage "Python tests (module, stub, scripts)" py_tests
stage "Blender tests" /usr/bin/python3 "$root/blender_tests/run.py"
# The same Blender tests on PyPI's bpy for each release of native/python/blender_pythons.txt (4.2, 4.5, 5.0, 5.2, 5.3):
# venvs in build/bpy/<version>, each deleted with its wheel once its tests ran but the extension builder's, which the
# platform stage's zips use (--prune: at most two releases besides that one on disk, the next one made while the tests of
# one run; bpy_matrix.py without it keeps them all). Each release runs its files two at a time (blender_tests/run.py).
# The LTS releases and the newest (4.2, 4.5, 5.2, 5.3); 5.0, between two LTSes, is left out for time
# (COVERBAL_BPY_RELEASES=4.2,4.5,5.0,5.2,5.3 or bpy_matrix.py without --only runs every release).
bpy_releases="${COVERBAL_BPY_RELEASES:-4.2,4.5,5.2,5.3}"
if [[ "${COVERBAL_SKIP_BPY:-0}" != 1 ]]; then
  stage "Blender tests on PyPI bpy (${bpy_releases//,/, })" /usr/bin/python3 "$root/blender_tests/bpy_matrix.py" \
    --build "$root/build" --prune --only "$bpy_releases"
fi
# Windows and macOS, cross-built here (toolchain, dependencies and builds cached in build/platforms/).
platform_tests() {
  local python built=0
  wait "$platform_builds_pid" && built=1
  platform_builds_pid=""  # waited for: nothing left to stop
  trap - EXIT
  if ((!built)); then
    echo "the Windows or macOS build failed (build/platforms.log):"
    tail -40 "$root/build/platforms.log"
    return 1
  fi
  grep -E "^(build_platforms: .* built in|platform builds:)" "$root/build/platforms.log"
  python="$("$root/scripts/tools_venv.sh" "$root/build")" || return 1
  COVERBAL_TEST_PLATFORMS="windows-x64 macos-arm64" COVERBAL_PLATFORMS_BUILD="$root/build" PYTHONPATH="$module_dir:$root/addon${PYTHONPATH:+:$PYTHONPATH}" \
    "$python" -m pytest -q -p no:cacheprovider -rs "$root/scripts/tests/test_platforms.py"
}
if [[ "${COVERBAL_SKIP_PLATFORMS:-0}" != 1 ]]; then
  stage "Windows x64 and macOS arm64 builds (Windows tests under Wine, imports, zips)" platform_tests
fi
fuzz_seconds="${COVERBAL_FUZZ_SECONDS:-15}"
if ((fuzz_seconds > 0)); then
  stage "Fuzzers (${fuzz_seconds} s each)" "$root/scripts/fuzz.sh" "$fuzz_seconds"
fi

echo
echo "=== summary (setup and build: ${setup_seconds} s; whole command: ${SECONDS} s)"
printf '%s\n' "${timings[@]}"
total=$((passed_stages + ${#failed_stages[@]}))
for s in "${failed_stages[@]}"; do echo "FAILED: $s"; done
echo "stages: ${passed_stages} passed, ${#failed_stages[@]} failed"
[[ ${#failed_stages[@]} -eq 0 ]]

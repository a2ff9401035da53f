#!/usr/bin/env bash
# Builds Coverbal for the other release platforms on this Debian machine, with a pinned zig (PyPI's ziglang) as
# the cross compiler: the core, the coverbal CLI (coverbal.exe on Windows), the GoogleTest programs and the
# _coverbal module for each Python of native/python/blender_pythons.txt (3.11, 3.13), per platform:
#   windows-x64   x86_64-windows-gnu (links Windows' UCRT, the C runtime of Blender's Python; libc++ static)
#   macos-arm64   aarch64-macos.11.0 (ad-hoc signed)
#   macos-x64     x86_64-macos.11.0
# Steps per platform: scripts/platforms/toolchain.sh (zig), scripts/platforms/deps.sh (libsamplerate, GoogleTest,
# Eigen, nlohmann-json from Debian's sources; libsndfile with its codecs from PyPI's soundfile wheel, OpenBLAS from
# PyPI's scipy-openblas32), scripts/platforms/python_dev.sh (Python headers; pythonXY.dll import library), then CMake
# with cmake/toolchains/zig.cmake into BUILD_DIR/platforms/PLATFORM/build. Everything is cached inside BUILD_DIR;
# nothing is installed outside it except Debian packages (wine for the Windows checks: scripts/apt-packages-test.txt).
# docs/platforms.md says what each dependency is and why.
#
# usage: scripts/build_platforms.sh [--build-dir DIR] [--no-tests] [PLATFORM ...]   (default: build, all three)
#   --no-tests   leave out the GoogleTest programs (the test command runs them for Windows only, under Wine)
# Prints each platform's build folder on stdout.
# SPDX-License-Identifier: GPL-3.0-or-later
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build"
platforms=()
tests=ON
while (($#)); do
  case "$1" in
    --build-dir) build="${2:?--build-dir needs a folder}"; shift 2 ;;
    --no-tests) tests=OFF; shift ;;
    -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
    windows-x64|macos-arm64|macos-x64) platforms+=("$1"); shift ;;
    *) echo "build_platforms: unknown argument '$1' (platforms: windows-x64 macos-arm64 macos-x64)" >&2; exit 2 ;;
  esac
done
((${#platforms[@]})) || platforms=(windows-x64 macos-arm64 macos-x64)
build="$(mkdir -p "$build" && cd "$build" && pwd)"
die() { echo "build_platforms: $*" >&2; exit 1; }
jobs="${COVERBAL_JOBS:-$(nproc)}"
generator="Unix Makefiles"
command -v ninja >/dev/null && generator=Ninja

bin="$("$root/scripts/platforms/toolchain.sh" "$build")" || die "toolchain.sh failed"
top="$(cd "$bin/.." && pwd)"
# pybind11 (header-only) from PyPI, the version scripts/python_build_deps.sh pins: a cross build must not see the
# host's /usr/include through Debian's pybind11-dev.
pybind11_version="$(sed -n 's/^PYBIND11_VERSION=//p' "$root/scripts/python_build_deps.sh")"
pybind11="$top/pybind11-$pybind11_version"
if [[ ! -f "$pybind11/pybind11/share/cmake/pybind11/pybind11Config.cmake" ]]; then
  tmp="$(mktemp -d)"
  /usr/bin/python3 -m pip download --quiet --disable-pip-version-check --no-deps --only-binary=:all: \
    -d "$tmp" "pybind11==$pybind11_version" >&2 || die "pip download pybind11==$pybind11_version failed"
  rm -rf "$pybind11"
  /usr/bin/python3 -c 'import sys, zipfile; zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])' \
    "$tmp"/pybind11-"$pybind11_version"-*.whl "$pybind11"
  rm -rf "$tmp"
fi
versions="$(awk '/^[0-9]/ {print $2}' "$root/native/python/blender_pythons.txt" | sort -u)"

for platform in "${platforms[@]}"; do
  start=$SECONDS
  echo "build_platforms: $platform" >&2
  "$root/scripts/platforms/deps.sh" "$platform" "$build" >/dev/null || die "deps.sh $platform failed"
  for v in $versions; do
    "$root/scripts/platforms/python_dev.sh" "$platform" "$v" "$build" >/dev/null || die "python_dev.sh $platform $v failed"
  done
  out="$top/$platform/build"
  isa=()
  [[ "$platform" == *-x64 ]] && isa=(-DCOVERBAL_ISA=x86-64-v2)  # the same instruction-set floor as Linux's zip
  log="$top/$platform/configure.log"
  if ! cmake -S "$root" -B "$out" -G "$generator" --toolchain "$root/cmake/toolchains/zig.cmake" \
      -DCOVERBAL_PLATFORM="$platform" -DCOVERBAL_PLATFORM_BIN="$bin" -DCMAKE_BUILD_TYPE=Release \
      -DCOVERBAL_PYTHON_DEV="$top/python/$platform" -Dpybind11_DIR="$pybind11/pybind11/share/cmake/pybind11" \
      -DCOVERBAL_BUILD_BENCH=OFF -DCOVERBAL_BUILD_TESTS="$tests" "${isa[@]}" > "$log" 2>&1; then
    tail -n 30 "$log" >&2
    die "configuring $platform failed (log: $log)"
  fi
  if grep -q "No Python .* headers\|No import library" "$log"; then
    grep -A2 "No Python\|No import library" "$log" >&2
    die "$platform: a _coverbal module would be missing (log: $log)"
  fi
  cmake --build "$out" --parallel "$jobs" >&2 || die "building $platform failed"
  echo "build_platforms: $platform built in $((SECONDS - start)) s" >&2
  echo "$out"
done

#!/usr/bin/env bash
# Makes (once) the cross toolchain for the release platforms: a venv BUILD_DIR/platforms/venv with PyPI's ziglang
# (pinned below), and wrapper scripts in BUILD_DIR/platforms/bin that run zig for one target each:
#   <platform>-cc  <platform>-c++  <platform>-ar  <platform>-ranlib       for windows-x64, macos-arm64, macos-x64
#   windows-x64-dlltool  windows-x64-rc                                  (zig dlltool, zig rc)
#   windows-x64-run                                                      (runs a .exe under Wine, if installed)
#   zig                                                                  (plain zig with the build folder's caches)
# Zig keeps its caches (libc, libc++ and compiler-rt it builds once per target) in BUILD_DIR/platforms/zig-cache,
# never in the home folder. cmake/toolchains/zig.cmake uses these wrappers. Prints the bin folder.
#   scripts/platforms/toolchain.sh [BUILD_DIR]        (default build dir: build)
# Re-running is cheap: the venv is kept while its stamp names the pinned version; a wrapper is rewritten only
# when its text changes.
# SPDX-License-Identifier: GPL-3.0-or-later
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:-$root/build}"
ZIG_VERSION=0.17.1
mkdir -p "$build"
build="$(cd "$build" && pwd)"
top="$build/platforms"
venv="$top/venv"
bin="$top/bin"
cache="$top/zig-cache"
stamp="$venv/.ziglang-$ZIG_VERSION"

mkdir -p "$top"
# One run at a time makes or replaces the venv (deps.sh and the builds call this script too).
exec 9> "$top/.toolchain.lock"
flock 9
if [[ ! -f "$stamp" ]]; then
  echo "toolchain: ziglang $ZIG_VERSION from PyPI into $venv" >&2
  rm -rf "$venv"
  /usr/bin/python3 -m venv "$venv" >&2 ||
    { echo "toolchain: could not make a venv with /usr/bin/python3 (apt-get install python3-venv)" >&2; exit 1; }
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check --only-binary=:all: \
    "ziglang==$ZIG_VERSION" >&2 ||
    { echo "toolchain: pip could not install ziglang==$ZIG_VERSION into $venv" >&2; exit 1; }
  touch "$stamp"
fi
zigdir="$("$venv/bin/python" -c 'import os, ziglang; print(os.path.dirname(ziglang.__file__))')"
zig="$zigdir/zig"
[[ -x "$zig" ]] || { echo "toolchain: the ziglang wheel has no zig binary at $zig" >&2; exit 1; }
got="$("$zig" version)"
[[ "$got" == "$ZIG_VERSION" ]] || { echo "toolchain: $zig says version $got, expected $ZIG_VERSION" >&2; exit 1; }

mkdir -p "$bin" "$cache/global" "$cache/local"
# One wrapper: NAME, then the zig command line that comes before the caller's arguments.
wrapper() {
  local name="$1"; shift
  {
    echo '#!/bin/sh'
    echo "# Written by scripts/platforms/toolchain.sh (zig $ZIG_VERSION); rewritten on each run."
    printf 'ZIG_GLOBAL_CACHE_DIR=%q\n' "$cache/global"
    printf 'ZIG_LOCAL_CACHE_DIR=%q\n' "$cache/local"
    echo 'export ZIG_GLOBAL_CACHE_DIR ZIG_LOCAL_CACHE_DIR'
    printf 'exec %q' "$zig"; printf ' %q' "$@"; echo ' "$@"'
  } > "$bin/$name.tmp"
  install_wrapper "$name"
}
# Moves BIN/NAME.tmp into place unless NAME already says the same (no needless new timestamps).
install_wrapper() {
  chmod +x "$bin/$1.tmp"
  if cmp -s "$bin/$1.tmp" "$bin/$1"; then rm -f "$bin/$1.tmp"; else mv -f "$bin/$1.tmp" "$bin/$1"; fi
}
# The zig target of each platform (macOS 11.0 is the oldest that runs on Apple silicon; zig's own floor).
triple() {
  case "$1" in
    windows-x64) echo x86_64-windows-gnu ;;
    macos-arm64) echo aarch64-macos.11.0 ;;
    macos-x64) echo x86_64-macos.11.0 ;;
    *) echo "toolchain: unknown platform $1" >&2; return 1 ;;
  esac
}
wrapper zig
for platform in windows-x64 macos-arm64 macos-x64; do
  target="$(triple "$platform")"
  wrapper "$platform-cc" cc -target "$target"
  wrapper "$platform-c++" c++ -target "$target"
  case "$platform" in
    # Apple's linker and libtool expect BSD archives (with a __.SYMDEF index); llvm-ar writes GNU ones by default.
    macos-*) wrapper "$platform-ar" ar --format=darwin ;;
    *) wrapper "$platform-ar" ar ;;
  esac
  wrapper "$platform-ranlib" ranlib
done
wrapper windows-x64-dlltool dlltool -m i386:x86-64
wrapper windows-x64-rc rc
# Runs a Windows program under Wine (Debian's wine64 package), with a Wine prefix of its own in the build folder
# and the deps' bin folder (DLLs) on its search path; cmake/toolchains/zig.cmake makes it the cross-compiling
# emulator, so ctest and gtest_discover_tests run the tests through it.
{
  echo '#!/bin/sh'
  echo '# Written by scripts/platforms/toolchain.sh; rewritten on each run.'
  printf 'WINEPREFIX="${WINEPREFIX:-%s}"\n' "$top/wine"
  echo 'WINEDEBUG="${WINEDEBUG:--all}"'
  dlls="$top/windows-x64/deps/bin"
  printf 'deps=%q\n' "Z:${dlls//\//\\}"  # Wine's search path takes Windows paths; Z: is the Unix root
  echo 'if [ -n "${WINEPATH:-}" ]; then WINEPATH="$WINEPATH;$deps"; else WINEPATH="$deps"; fi'
  echo 'export WINEPREFIX WINEDEBUG WINEPATH'
  echo 'for wine in "$(command -v wine || :)" "$(command -v wine64 || :)" /usr/lib/wine/wine64 /usr/lib/wine/wine; do'
  echo '  if [ -n "$wine" ] && [ -x "$wine" ]; then mkdir -p "$WINEPREFIX"; exec "$wine" "$@"; fi'
  echo 'done'
  echo 'echo "windows-x64-run: no Wine found (apt-get install wine64)" >&2'
  echo 'exit 127'
} > "$bin/windows-x64-run.tmp"
install_wrapper windows-x64-run
echo "$bin"

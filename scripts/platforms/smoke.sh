#!/usr/bin/env bash
# Checks one platform's cross toolchain and deps (scripts/platforms/toolchain.sh, deps.sh) with the small project
# scripts/platforms/smoke: builds it with cmake/toolchains/zig.cmake into BUILD_DIR/platforms/PLATFORM/smoke, then
#   windows-x64: checks that the programs import only Windows' own DLLs and the bundled DLLs, runs ctest and
#                the program on AUDIO under Wine (Debian's wine64; a Wine prefix in the build folder), and compares
#                the frame count and rate it prints with the FLAC file's own STREAMINFO;
#   macos-*:     links only, then checks with llvm-otool that the programs load only /usr/lib/libSystem*,
#                /usr/lib/libc++* and @rpath/@loader_path libsndfile and OpenBLAS, that the minimum macOS is at most 11.0, and
#                that they carry a code signature (required on arm64; a warning on x86_64).
#   scripts/platforms/smoke.sh PLATFORM [BUILD_DIR] [AUDIO]
#   (default build dir: build; AUDIO defaults to shared/data/speech/jfk.flac beside the checkout when it exists)
# SPDX-License-Identifier: GPL-3.0-or-later
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
platform="${1:?usage: smoke.sh PLATFORM [BUILD_DIR] [AUDIO]   (PLATFORM: windows-x64, macos-arm64, macos-x64)}"
build="${2:-$root/build}"
audio="${3:-}"
die() { echo "smoke: $*" >&2; exit 1; }
if [[ -z "$audio" && -f "$root/../shared/data/speech/jfk.flac" ]]; then
  audio="$(cd "$root/../shared/data/speech" && pwd)/jfk.flac"
fi
[[ -z "$audio" || -f "$audio" ]] || die "no audio file $audio"

bin="$("$here/toolchain.sh" "$build")"
prefix="$("$here/deps.sh" "$platform" "$build")"
out="$(cd "$bin/.." && pwd)/$platform/smoke"
generator="Unix Makefiles"
command -v ninja >/dev/null && generator=Ninja
rm -rf "$out"
cmake -S "$here/smoke" -B "$out" -G "$generator" -DCMAKE_TOOLCHAIN_FILE="$root/cmake/toolchains/zig.cmake" \
  -DCOVERBAL_PLATFORM="$platform" -DCOVERBAL_PLATFORM_BIN="$bin" -DCMAKE_BUILD_TYPE=Release \
  -DSMOKE_AUDIO="$audio" > "$out.configure.log" 2>&1 || { tail -n 30 "$out.configure.log" >&2; die "configure failed ($out.configure.log)"; }
grep '^-- smoke:' "$out.configure.log" >&2 || true
cmake --build "$out" --parallel "${COVERBAL_JOBS:-2}" >&2 || die "build failed ($out)"

# The frame count and rate in a FLAC file's STREAMINFO block, read here without libsndfile.
flac_info() {
  python3 - "$1" <<'EOF'
import struct, sys
with open(sys.argv[1], "rb") as f:
    head = f.read(42)
if head[:4] != b"fLaC" or head[4] & 0x7F != 0:
    sys.exit(f"{sys.argv[1]}: not a FLAC file with STREAMINFO first")
info = int.from_bytes(head[18:26], "big")
rate, channels, samples = info >> 44, ((info >> 41) & 7) + 1, info & ((1 << 36) - 1)
print(samples, rate, channels)
EOF
}

if [[ "$platform" == windows-* ]]; then
  for exe in smoke smoke_test; do
    imports="$(python3 "$here/pe_exports.py" imports "$out/$exe.exe")" || die "cannot read $out/$exe.exe"
    echo "smoke: $exe.exe imports: $(echo $imports)" >&2
    while read -r dll; do
      case "${dll,,}" in
        kernel32.dll|ntdll.dll|advapi32.dll|user32.dll|shell32.dll|shlwapi.dll|ole32.dll|ws2_32.dll|bcrypt.dll|api-ms-win-*.dll|ucrtbase.dll|coverbal_openblas.dll|coverbal_sndfile.dll) ;;
        *) die "$exe.exe imports $dll (expected only Windows' own DLLs, coverbal_sndfile.dll and coverbal_openblas.dll)" ;;
      esac
    done <<< "$imports"
  done
  for dll in coverbal_sndfile.dll coverbal_openblas.dll; do
    [[ -f "$out/$dll" ]] || die "$dll is not beside the programs in $out"
  done
  "$bin/windows-x64-run" cmd /c ver > /dev/null 2>&1 || true  # makes the Wine prefix before the timed runs
  (cd "$out" && ctest --output-on-failure) || die "ctest under Wine failed ($out)"
  if [[ -n "$audio" ]]; then
    line="$(cd "$out" && "$bin/windows-x64-run" ./smoke.exe "$audio" | tr -d '\r')" || die "smoke.exe $audio failed"
    echo "smoke: smoke.exe $(basename "$audio"): $line" >&2
    if [[ "$audio" == *.flac ]]; then
      read -r frames rate channels <<< "$(flac_info "$audio")"
      [[ "$line" == *"\"frames\":$frames,"* && "$line" == *"\"rate\":$rate,"* ]] ||
        die "smoke.exe says '$line' but STREAMINFO of $audio says $frames frames at $rate Hz"
      echo "smoke: matches STREAMINFO: $frames frames, $rate Hz, $channels channel(s)" >&2
    fi
  fi
else
  otool=""
  for candidate in llvm-otool $(compgen -c llvm-otool- | sort -t- -k3 -n -r); do
    command -v "$candidate" > /dev/null && { otool="$candidate"; break; }
  done
  [[ -n "$otool" ]] || die "no llvm-otool found (apt-get install llvm)"
  for exe in smoke smoke_test; do
    f="$out/$exe"
    libs="$("$otool" -L "$f" | tail -n +2 | awk '{print $1}')"
    echo "smoke: $exe loads: $(echo $libs)" >&2
    while read -r lib; do
      case "$lib" in
        /usr/lib/libSystem*|/usr/lib/libc++*|@rpath/libscipy_openblas.dylib|@rpath/libsndfile.1.dylib|@loader_path/*) ;;
        *) die "$exe loads $lib (expected only libSystem, libc++ and @rpath libsndfile and OpenBLAS)" ;;
      esac
    done <<< "$libs"
    loads="$("$otool" -l "$f")"
    minos="$(awk '/cmd LC_BUILD_VERSION/ {b=1} b && $1 == "minos" {print $2; exit}' <<< "$loads")"
    [[ -n "$minos" ]] || minos="$(awk '/cmd LC_VERSION_MIN_MACOSX/ {b=1} b && $1 == "version" {print $2; exit}' <<< "$loads")"
    [[ -n "$minos" ]] || die "$exe has no LC_BUILD_VERSION/LC_VERSION_MIN_MACOSX"
    [[ "$(printf '%s\n' "$minos" 11.0 | sort -V | tail -n1)" == 11.0 ]] || die "$exe needs macOS $minos (> 11.0)"
    rpaths="$(awk '/cmd LC_RPATH/ {b=1} b && $1 == "path" {print $2; b=0}' <<< "$loads")"
    echo "smoke: $exe minos $minos, rpath: $(echo $rpaths)" >&2
    if grep -q 'cmd LC_CODE_SIGNATURE' <<< "$loads"; then
      echo "smoke: $exe has an LC_CODE_SIGNATURE" >&2
    elif [[ "$platform" == macos-arm64 ]]; then
      die "$exe has no LC_CODE_SIGNATURE (arm64 macOS runs only signed code)"
    else
      echo "smoke: WARNING: $exe has no LC_CODE_SIGNATURE (x86_64 macOS runs unsigned code; Apple's ld signs" \
           "only arm64 by default too)" >&2
    fi
  done
fi
echo "smoke: $platform OK ($out)" >&2

#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan, coverage on every library) and runs each for SECONDS:
#   scripts/fuzz.sh [SECONDS] [TARGET...]     (default 20 s each; targets: bvh audio model labels)
#   scripts/fuzz.sh --build-only              (build, run nothing; COVERBAL_FUZZ_BUILD=DIR builds elsewhere)
# Each fuzzer starts from its seeds (native/fuzz/seeds/<target>) and saved findings
# (native/fuzz/regressions/<target>) and keeps its growing corpus in build-fuzz/corpus/<target>. A crash,
# a sanitizer report, a leak, a timeout or running out of memory is a finding: the input is saved to
# build-fuzz/findings/<target>/ and the script exits 1. Copy a finding into native/fuzz/regressions/<target>/
# once fixed; the unit tests replay that folder in every build (ctest -R fuzz_regressions).
# SPDX-License-Identifier: GPL-3.0-or-later
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build_only=0
if [[ "${1:-}" == --build-only ]]; then
  build_only=1
  shift
fi
seconds="${1:-20}"
shift || true
targets=("$@")
((${#targets[@]})) || targets=(bvh audio model labels)
build="${COVERBAL_FUZZ_BUILD:-$root/build-fuzz}"

# clang and its fuzzer runtime (Debian 12: clang 14, Debian 13: clang 19; the runtime package is versioned).
sudo_cmd=()
[[ $(id -u) -ne 0 ]] && sudo_cmd=(sudo)
have() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }
if ! have clang; then
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends clang || exit 1
fi
major="$(clang --version | sed -n 's/.*clang version \([0-9]*\).*/\1/p' | head -1)"
# llvm-symbolizer of the same release: LeakSanitizer needs function names to apply native/fuzz/lsan.supp.
need=()
if [[ -z "$(clang -print-file-name=libclang_rt.fuzzer-x86_64.a | grep /)" ]] || \
   [[ ! -e "$(clang -print-file-name=libclang_rt.fuzzer-x86_64.a)" ]]; then
  need+=("libclang-rt-${major}-dev")
fi
symbolizer="/usr/lib/llvm-${major}/bin/llvm-symbolizer"
[[ -x "$symbolizer" ]] || need+=("llvm-${major}")
if ((${#need[@]})); then
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${need[@]}" || exit 1
fi
export ASAN_SYMBOLIZER_PATH="$symbolizer"

if [[ -f "$build/CMakeCache.txt" ]] && ! grep -q "COVERBAL_BUILD_FUZZERS:BOOL=ON" "$build/CMakeCache.txt"; then
  rm -rf "$build"
fi
mkdir -p "$build"
# COVERBAL_FUZZ_WITH_TESTS=1: the unit tests too, so one clang ASan/UBSan build serves ctest and the fuzzers
# (scripts/test.sh does that in build-asan).
tests=OFF
[[ "${COVERBAL_FUZZ_WITH_TESTS:-0}" == 1 ]] && tests=ON
# Line tables only for debug information: what the sanitizers' and libFuzzer's stack traces need (file and line), for
# less compile and link time than full -g.
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCOVERBAL_BUILD_FUZZERS=ON \
  "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -gline-tables-only -DNDEBUG" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O2 -gline-tables-only -DNDEBUG" \
  -DCOVERBAL_SANITIZE=ON -DCOVERBAL_BUILD_PYTHON=OFF -DCOVERBAL_BUILD_TESTS="$tests" -DCOVERBAL_BUILD_BENCH=OFF \
  > "$build/configure.log" 2>&1 || { cat "$build/configure.log"; exit 1; }
if [[ "$tests" == ON ]]; then
  cmake --build "$build" -j "$(nproc)" > "$build/build.log" 2>&1 || { tail -40 "$build/build.log"; exit 1; }
else
  cmake --build "$build" -j "$(nproc)" --target "${targets[@]/#/fuzz_}" > "$build/build.log" 2>&1 \
    || { tail -40 "$build/build.log"; exit 1; }
fi
((build_only)) && exit 0

# Known leaks inside system libraries, not ours (each line says why).
export LSAN_OPTIONS="suppressions=$root/native/fuzz/lsan.supp:print_suppressions=0"
export ASAN_OPTIONS="abort_on_error=1:detect_leaks=1:allocator_may_return_null=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export TMPDIR="$build/tmp"
mkdir -p "$TMPDIR"

failed=()
for t in "${targets[@]}"; do
  seeds="$root/native/fuzz/seeds/$t"
  regressions="$root/native/fuzz/regressions/$t"
  corpus="$build/corpus/$t"
  findings="$build/findings/$t"
  mkdir -p "$corpus" "$findings"
  dirs=("$corpus" "$seeds")
  [[ -d "$regressions" ]] && dirs+=("$regressions")
  # Inputs a little larger than the largest seed (a model seed is tens of kB, text seeds far less).
  largest=$(find "$seeds" "$regressions" -type f -printf '%s\n' 2>/dev/null | sort -n | tail -1)
  max_len=$(( ${largest:-0} + 4096 ))
  ((max_len < 16384)) && max_len=16384
  log="$build/fuzz_$t.log"
  "$build/native/fuzz/fuzz_$t" -max_total_time="$seconds" -max_len="$max_len" -timeout=20 -rss_limit_mb=3072 \
    -print_final_stats=1 -artifact_prefix="$findings/" "${dirs[@]}" > "$log" 2>&1
  status=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1)
  if ((status == 0)); then
    echo "fuzz $t: clean, ${runs:-?} inputs in ${seconds} s (${cov:-cov: ?}, corpus $(ls "$corpus" | wc -l) files)"
  else
    failed+=("$t")
    echo "fuzz $t: FINDING (exit $status), input saved in $findings/:"
    grep -E "ERROR|fuzz finding|SUMMARY|runtime error|Test unit written" "$log" | head -20
    echo "  full log: $log"
  fi
done
if ((${#failed[@]})); then
  echo "fuzz: findings in ${failed[*]}"
  exit 1
fi
echo "fuzz: ${#targets[@]} fuzzers clean"

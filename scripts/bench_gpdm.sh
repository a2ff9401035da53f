#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# GPDM evaluation time vs N (500..4000, D=36, Q=9) beside the dpotrf+dpotri floor, measured in the same run.
# Usage: scripts/bench_gpdm.sh [build-dir] [threads]   (default build, 2 OpenBLAS threads)
set -eu
here=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$here/build}
threads=${2:-2}
cmake --build "$build" -j2 --target bench_gp_evaluation >/dev/null 2>&1
COVERBAL_BLAS_THREADS=$threads OPENBLAS_NUM_THREADS=$threads "$build/native/bench/bench_gp_evaluation" \
  --benchmark_format=json 2>/dev/null | python3 -c '
import json, sys
d = json.load(sys.stdin)
print("load average at start: %s" % (d["context"].get("load_avg"),))
print("%6s %10s %10s %7s %12s" % ("N", "floor_s", "eval_s", "ratio", "buffers_MiB"))
for b in d["benchmarks"]:
    n = b["name"].split("/")[1]
    print("%6s %10.3f %10.3f %7.2f %12.1f" % (n, b["floor_s"], b["eval_s"], b["ratio"], b["buffers_MiB"]))
'

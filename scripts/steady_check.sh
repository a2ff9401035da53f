#!/usr/bin/env bash
# Runs the tests that start and stop processes (coverbal bake, the Slurm and Flamenco farm tests, the Blender job
# tests) RUNS times in a row while stress-ng keeps every core busy, to show that no verdict depends on the
# machine's speed or load. Needs a build (scripts/setup.sh) and installs stress-ng (Debian's package) if missing.
#   scripts/steady_check.sh [RUNS] [--idle]        (default 10 runs; --idle: without the load)
# Prints one line per run and exits 1 if any run failed.
# SPDX-License-Identifier: GPL-3.0-or-later
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
runs=10
load=1
for a in "$@"; do
  case "$a" in
    --idle) load=0 ;;
    *) runs="$a" ;;
  esac
done
if ((load)) && ! command -v stress-ng >/dev/null; then
  sudo_cmd=()
  [[ $(id -u) -ne 0 ]] && sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq && DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq \
    --no-install-recommends stress-ng || exit 1
fi
export COVERBAL_MODULE_DIR="$root/build/native"
export COVERBAL_SHARED_DATA="${COVERBAL_SHARED_DATA:-$(cd "$root/.." && pwd)/shared/data}"
python="$("$root/scripts/tools_venv.sh" "$root/build")" || exit 1
stress_pid=""
if ((load)); then
  stress-ng --cpu "$(nproc)" --cpu-method matrixprod --quiet &
  stress_pid=$!
  trap 'kill "$stress_pid" 2>/dev/null; wait "$stress_pid" 2>/dev/null' EXIT
fi
failed=0
log="$root/build/steady_check.log"
: > "$log"
for ((i = 1; i <= runs; i++)); do
  start=$SECONDS
  PYTHONPATH="$root/build/native:$root/addon" "$python" -m pytest -q -p no:cacheprovider \
    "$root/scripts/tests/test_bake_cli.py" "$root/scripts/tests/test_farm_slurm.py" \
    "$root/scripts/tests/test_farm_flamenco.py" >> "$log" 2>&1
  py=$?
  /usr/bin/python3 "$root/blender_tests/run.py" "$root/blender_tests/test_addon_jobs.py" >> "$log" 2>&1
  bl=$?
  summary="$(grep -E '^[0-9]+ (passed|failed)' "$log" | tail -1)"
  echo "run $i/$runs ($( ((load)) && echo "stress-ng on $(nproc) cores" || echo idle)): pytest exit $py ($summary)," \
       "Blender job tests exit $bl, $((SECONDS - start)) s"
  ((py == 0 && bl == 0)) || failed=$((failed + 1))
done
echo "steady_check: $((runs - failed)) of $runs runs passed (log: $log)"
((failed == 0))

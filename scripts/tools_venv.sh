#!/usr/bin/env bash
# Makes (once) BUILD_DIR/venv-tools, a venv of the system Python (the one the module is built for) that also sees
# Debian's packages, with the PyPI tools of scripts/requirements-test.txt; prints its python. Reinstalls when the
# requirements change.
#   scripts/tools_venv.sh [BUILD_DIR]
# SPDX-License-Identifier: GPL-3.0-or-later
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build}"
venv="$build/venv-tools"
req="$root/scripts/requirements-test.txt"
stamp="$venv/.requirements"
if [[ ! -x "$venv/bin/python" ]]; then
  /usr/bin/python3 -m venv --system-site-packages "$venv" >&2
fi
if ! cmp -s "$req" "$stamp"; then
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$req" >&2
  cp "$req" "$stamp"
fi
echo "$venv/bin/python"

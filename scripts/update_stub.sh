#!/usr/bin/env bash
# Regenerates native/python/_coverbal.pyi, the type stub of the compiled module, from a built module
# (pybind11-stubgen, pinned in scripts/requirements-test.txt). native/python/tests/test_stub.py checks that the
# committed stub still describes the module.
#   scripts/update_stub.sh [BUILD_DIR]      (default: build)
# SPDX-License-Identifier: GPL-3.0-or-later
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build}"
python="$("$root/scripts/tools_venv.sh" "$build")"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
PYTHONPATH="$build/native" "$python" -m pybind11_stubgen _coverbal --numpy-array-wrap-with-annotated -o "$out"
cp "$out/_coverbal.pyi" "$root/native/python/_coverbal.pyi"
echo "wrote native/python/_coverbal.pyi"

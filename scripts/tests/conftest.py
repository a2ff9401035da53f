# SPDX-License-Identifier: GPL-3.0-or-later
"""Tests of scripts/: the scripts' folder goes on sys.path as when a script runs, so `import repo` and
`from eval import ...` mean what they mean there."""
import os
import sys

SCRIPTS = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if SCRIPTS not in sys.path:
    sys.path.insert(0, SCRIPTS)

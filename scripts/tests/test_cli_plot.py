# SPDX-License-Identifier: GPL-3.0-or-later
"""`coverbal ... --plot` draws with the Python the build found with numpy and matplotlib, not whatever `python3`
comes first on PATH (a venv, pyenv or conda Python without them), and a Python without them is named as such."""
import os
import subprocess

import pytest

import repo

SPEECH = os.path.join(repo.ASSETS, "speech", "jfk.flac")


def coverbal():
    path = os.path.join(repo.module_dir(), "coverbal")
    if not os.access(path, os.X_OK):
        pytest.skip("no coverbal binary at %s: build it with scripts/setup.sh" % path)
    return path


def bare_python(folder):
    """A `python3` that sees no site-packages (so no numpy or matplotlib), like a fresh venv's."""
    folder.mkdir(exist_ok=True)
    path = folder / "python3"
    path.write_text("#!/bin/sh\nexec /usr/bin/python3 -I -S \"$@\"\n")
    path.chmod(0o755)
    probe = subprocess.run([str(path), "-c", "import matplotlib"], stderr=subprocess.DEVNULL, timeout=60)
    assert probe.returncode != 0, "the bare Python imports matplotlib: the test would prove nothing"
    return path


def plot(tmp_path, env):
    out = tmp_path / "features.png"
    proc = subprocess.run([coverbal(), "features", SPEECH, "--plot", str(out)], env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, universal_newlines=True, timeout=300)
    return proc, out


def test_plot_uses_the_python_the_build_found_not_path(tmp_path):
    bare = bare_python(tmp_path / "bin")
    env = dict(os.environ, PATH="%s:%s" % (bare.parent, os.environ.get("PATH", "")))
    env.pop("COVERBAL_PYTHON", None)
    proc, out = plot(tmp_path, env)
    if proc.returncode != 0 and "has no numpy or matplotlib" in proc.stderr and str(bare) in proc.stderr:
        pytest.fail("the plot ran PATH's python3 although the build found one with matplotlib: " + proc.stderr)
    assert proc.returncode == 0, proc.stderr
    with open(out, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"


def test_a_python_without_matplotlib_is_named(tmp_path):
    bare = bare_python(tmp_path / "bin")
    proc, out = plot(tmp_path, dict(os.environ, COVERBAL_PYTHON=str(bare)))
    assert proc.returncode == 1, proc.stderr
    assert "cannot plot: %s has no numpy or matplotlib" % bare in proc.stderr, proc.stderr
    assert str(out) in proc.stderr  # the error names the output it could not write
    assert not out.exists()

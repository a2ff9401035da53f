# SPDX-License-Identifier: GPL-3.0-or-later
"""The setup scripts on the machines a newcomer may have: the apt source layouts of a fresh Debian 12 or 13
(scripts/python_headers.sh), and scripts/build_addon.sh given a build folder that does not exist yet."""
import os
import subprocess

import pytest

import repo

HEADERS = os.path.join(repo.SCRIPTS, "python_headers.sh")


@pytest.mark.parametrize("layout", ["deb822", "one-line", "one-line-in-parts", "both", "none"])
def test_python_headers_finds_the_mirror_in_any_apt_layout(tmp_path, layout):
    """Debian 13 writes deb822 .sources files, Debian 12 and debootstrap a one-line sources.list; a layout
    that is absent is no error (it used to end the script under set -e with nothing said)."""
    etc = tmp_path / "apt"
    (etc / "sources.list.d").mkdir(parents=True)
    if layout in ("deb822", "both"):
        (etc / "sources.list.d" / "debian.sources").write_text(
            "Types: deb\nURIs: http://deb822.example/debian\nSuites: trixie\nComponents: main\n")
    if layout in ("one-line", "both"):
        (etc / "sources.list").write_text("# comment\ndeb http://oneline.example/debian bookworm main\n")
    if layout == "one-line-in-parts":
        (etc / "sources.list.d" / "mirror.list").write_text("deb [arch=amd64] http://parts.example/debian/ "
                                                             "bookworm main\n")
    proc = subprocess.run(["bash", HEADERS, "--mirror"], env=dict(os.environ, COVERBAL_APT_ETC=str(etc)),
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, universal_newlines=True, timeout=60)
    expected = {"deb822": "http://deb822.example/debian", "both": "http://deb822.example/debian",
                "one-line": "http://oneline.example/debian", "one-line-in-parts": "http://parts.example/debian"}
    if layout == "none":
        assert proc.returncode == 1 and "no Debian mirror found" in proc.stderr, proc.stderr
        assert "sources.list" in proc.stderr  # it says where it looked
    else:
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.strip() == expected[layout]


def test_build_addon_builds_a_fresh_folder_the_way_setup_does(tmp_path):
    """A fresh folder used to be configured without the step that fetches each Python's headers and pybind11
    (so no module was built and the script failed with "no _coverbal*.so"). It now goes through scripts/setup.sh:
    seen here by a cmake that records its calls and stops at the first (the build itself is not repeated)."""
    shim = tmp_path / "bin"
    shim.mkdir()
    calls = tmp_path / "cmake_calls.txt"
    (shim / "cmake").write_text('#!/bin/sh\necho "$@" >> %s\necho "recording cmake: stopping here"\nexit 1\n' % calls)
    (shim / "cmake").chmod(0o755)
    build = tmp_path / "fresh_build"
    proc = subprocess.run(["bash", os.path.join(repo.SCRIPTS, "build_addon.sh"), str(build), str(tmp_path / "a.zip")],
                          env=dict(os.environ, PATH="%s:%s" % (shim, os.environ["PATH"])), stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, universal_newlines=True, timeout=300)
    assert proc.returncode != 0, proc.stdout
    assert "building it with scripts/setup.sh" in proc.stdout, proc.stdout
    first = calls.read_text().splitlines()[0].split()
    assert first[:4] == ["-S", repo.ROOT, "-B", str(build)] and "-DCMAKE_BUILD_TYPE=Release" in first, first
    # setup.sh's own configure log, which the fetch step reads after it
    assert "recording cmake" in (build / "configure.log").read_text()

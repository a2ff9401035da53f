# SPDX-License-Identifier: GPL-3.0-or-later
"""What every tracked file must never hold, binary files (seeds, models, fixtures) included: a path that exists
on one machine only. Another checkout, a user's machine or CI would find nothing there, and a temporary path in
a model's provenance tells a stranger about the machine that made it."""
import os
import re
import subprocess

import pytest

import repo


def tracked_files():
    try:
        out = subprocess.run(["git", "-C", repo.ROOT, "ls-files", "-z"], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, check=True, timeout=60).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        pytest.skip("not a git checkout (%s): no list of tracked files" % e)
    return [p for p in out.decode("utf-8", "surrogateescape").split("\0") if p]


def machine_paths():
    """(label, regex) of the paths that belong to this machine or to a temporary folder of one."""
    tmp = b"/" + b"tmp/"  # spelt in pieces, so that this file does not hold what it looks for
    found = [("a tempfile folder", re.escape(tmp) + rb"tmp[A-Za-z0-9_]{6,}"),
             ("a pytest folder", re.escape(tmp) + b"pytest-of-")]
    checkout = os.path.realpath(repo.ROOT)
    for label, path in (("this checkout", checkout), ("the shared folder beside it",
                                                     os.path.join(os.path.dirname(checkout), "shared"))):
        found.append((label, re.escape(path.encode()) + rb"(/|\b)"))
    home = os.path.realpath(os.path.expanduser("~"))
    if home not in ("/", "") and not checkout.startswith(home + os.sep):
        found.append(("the home folder", re.escape(home.encode()) + rb"/"))
    return found


def test_no_tracked_file_holds_a_path_of_one_machine():
    patterns = [(label, re.compile(rx)) for label, rx in machine_paths()]
    bad = []
    for rel in tracked_files():
        path = os.path.join(repo.ROOT, rel)
        if not os.path.isfile(path) or os.path.islink(path):
            continue
        with open(path, "rb") as fh:
            data = fh.read()
        for label, rx in patterns:
            m = rx.search(data)
            if m:
                bad.append("%s holds %s: %r" % (rel, label, data[max(0, m.start() - 20):m.end() + 40]))
    assert not bad, "\n".join(bad)


def test_the_machine_path_check_sees_a_provenance_path(tmp_path):
    """The check above can fail: a model provenance with a temporary path is caught."""
    sample = b'{"files": [{"bvh": "/' + b'tmp/tmpvxa6mbkz/take.bvh"}]}'
    assert any(re.search(rx, sample) for _, rx in machine_paths())

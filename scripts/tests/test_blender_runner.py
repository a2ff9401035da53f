# SPDX-License-Identifier: GPL-3.0-or-later
"""blender_tests/run.py: a file that runs past --timeout fails by name, with the output it printed, and its Blender
and what that Blender started are killed; a file that ends in time passes. A stand-in `blender` (a shell script)
plays Blender, so the test needs none."""
import os
import subprocess
import sys
import time

import repo

RUNNER = os.path.join(repo.ROOT, "blender_tests", "run.py")


def stand_in(tmp_path):
    """A `blender` that runs the --python file with this Python, as Blender would, its output on stdout."""
    exe = tmp_path / "blender"
    exe.write_text('#!/bin/sh\nwhile [ "$1" != "--python" ]; do shift; done\nexec "%s" "$2"\n' % sys.executable)
    exe.chmod(0o755)
    return str(exe)


def run(tmp_path, files, timeout):
    return subprocess.run([sys.executable, RUNNER, "--blender", stand_in(tmp_path), "--no-decoys", "--jobs", "2",
                           "--timeout", str(timeout)] + [str(f) for f in files], stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=300)


def test_a_file_past_its_timeout_fails_and_what_it_started_is_killed(tmp_path):
    marker = tmp_path / "child.pid"
    stuck = tmp_path / "test_stuck.py"
    # Prints, starts a child that outlives it unless its session is killed, then waits for ever.
    stuck.write_text("import subprocess, sys, time\n"
                     "print('started the stuck file', flush=True)\n"
                     "child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(600)'])\n"
                     "open(%r, 'w').write(str(child.pid))\n"
                     "while True:\n    time.sleep(1)\n" % str(marker))
    quick = tmp_path / "test_quick.py"
    quick.write_text("print('Ran 1 test in 0.001s')\nprint('OK')\n")
    proc = run(tmp_path, [stuck, quick], timeout=5)
    assert proc.returncode == 1, proc.stdout
    assert "FAIL test_stuck.py" in proc.stdout and "still running after 5 s: killed" in proc.stdout, proc.stdout
    assert "started the stuck file" in proc.stdout  # the output so far is shown
    assert "ok   test_quick.py" in proc.stdout
    assert "1 passed, 1 failed" in proc.stdout
    pid = int(marker.read_text())
    for _ in range(600):  # the kill is sent before run.py returns: its effect is observed, at most 30 s
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            break
        with open("/proc/%d/stat" % pid) as f:
            if f.read().split()[2] == "Z":  # killed, not yet reaped by its (reparented) parent
                break
        time.sleep(0.05)
    else:
        raise AssertionError("the stuck file's child %d is still running" % pid)

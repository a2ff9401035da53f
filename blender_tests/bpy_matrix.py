#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""The Blender tests on PyPI's ``bpy`` releases (Blender as a Python module), one venv per release.

Which releases, and which Python each embeds, is native/python/blender_pythons.txt (third column: the bpy
pin). Each venv is BUILD/bpy/<version> (kept between runs), made from a Python of that version found on
this machine (the distribution's /usr/bin/pythonX.Y, PATH, pyenv), with the wheels cached in BUILD/bpy/wheels.
With --prune (the test command) each release's venv and wheel are deleted once its tests ran (but the venv of
the extension builder, EXTENSION_BUILDER_SERIES), and pip keeps no cache of its own: about 2.5 GB of disk at most
instead of 7 GB for the five releases when one release was made at a time; the next release's venv is now made while
the tests of one run, so two of them (and the kept one) can be on disk at once.
A release whose Python this machine lacks is reported as skipped, naming the fix. The tests run through
blender_tests/run.py --bpy VENV (bpy_blender.py plays Blender's command line).

usage: bpy_matrix.py [--build BUILD] [--only 4.5,5.3] [--prune] [--setup-only] [--list] [-- run.py args and FILES]
"""
import argparse
import concurrent.futures
import glob
import os
import re
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
import blender_test_support as support  # noqa: E402


# The Blenders whose extension builder makes the Windows and macOS zips (scripts/build_extensions.py), in order of
# preference (LTSes of blender_pythons.txt): the first whose Python this machine has (Debian 13 has no 3.11;
# Debian 12 no 3.13 but pyenv's). --prune keeps that one venv for the zips.
EXTENSION_BUILDER_SERIES = ("4.5", "5.2")


def _version_of(exe):
    try:
        out = subprocess.run([exe, "-c", "import sys, venv; print('%d.%d' % sys.version_info[:2])"],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def find_python(version):
    """An interpreter of Python `version` (e.g. '3.13') able to make a venv, or None. Same order as
    native/python/pythons.cmake: the distribution's, PATH, pyenv, /usr/local/bin."""
    name = "python" + version
    candidates = [os.path.join("/usr/bin", name), shutil.which(name)]
    for root in (os.environ.get("PYENV_ROOT"), os.path.expanduser("~/.pyenv")):
        if root:
            candidates += sorted(glob.glob(os.path.join(root, "versions", version + "*", "bin", name)), reverse=True)
    candidates.append(os.path.join("/usr/local/bin", name))
    for exe in candidates:
        if exe and os.path.exists(exe) and _version_of(exe) == version:
            # A pyenv shim on PATH resolves to some version or fails; _version_of() checked which.
            return exe
    return None


def ensure_venv(build, bpy_version, python_version, log=print, cache=True):
    """Path of the python of BUILD/bpy/<bpy_version> with bpy==bpy_version installed (made once). With
    cache False pip writes nothing to its own cache (the wheel still lands in BUILD/bpy/wheels)."""
    venv = os.path.join(build, "bpy", bpy_version)
    py = os.path.join(venv, "bin", "python")
    stamp = os.path.join(venv, ".coverbal-bpy")
    if os.path.exists(stamp) and open(stamp).read().strip() == bpy_version:
        return py
    base = find_python(python_version)
    if base is None:
        raise LookupError("no Python %s on this machine to run bpy %s (Debian 12 has 3.11, Debian 13 3.13; "
                          "install it with pyenv or the other Debian's packages)" % (python_version, bpy_version))
    wheels = os.path.join(build, "bpy", "wheels")
    os.makedirs(wheels, exist_ok=True)
    shutil.rmtree(venv, ignore_errors=True)
    log("bpy %s: venv from %s" % (bpy_version, base))
    subprocess.run([base, "-m", "venv", venv], check=True)
    pip = [py, "-m", "pip", "--disable-pip-version-check", "-q"] + ([] if cache else ["--no-cache-dir"])
    # The wheels are kept in the build folder: a second run installs without the network.
    if subprocess.run(pip + ["install", "--no-index", "--find-links", wheels, "bpy==" + bpy_version],
                      stderr=subprocess.DEVNULL).returncode != 0:
        subprocess.run(pip + ["download", "-d", wheels, "bpy==" + bpy_version], check=True)
        subprocess.run(pip + ["install", "--no-index", "--find-links", wheels, "bpy==" + bpy_version], check=True)
    with open(stamp, "w") as fh:
        fh.write(bpy_version + "\n")
    return py


def extension_builder():
    """The blender_pythons.txt row (blender, python, bpy, note) whose bpy builds the extension zips, or None."""
    rows = {r[0]: r for r in support.blender_pythons() if r[2]}
    for series in EXTENSION_BUILDER_SERIES:
        if series in rows and find_python(rows[series][1]):
            return rows[series]
    return None


def prune(build, bpy_version):
    """Deletes the venv of bpy_version and its wheel from BUILD/bpy/wheels (the other wheels stay: numpy and
    the like are shared and small)."""
    shutil.rmtree(os.path.join(build, "bpy", bpy_version), ignore_errors=True)
    for whl in glob.glob(os.path.join(build, "bpy", "wheels", "bpy-%s-*.whl" % bpy_version)):
        os.remove(whl)


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--build", default=os.path.join(ROOT, "build"))
    parser.add_argument("--only", help="comma-separated Blender series of blender_pythons.txt (e.g. 4.5,5.3)")
    parser.add_argument("--prune", action="store_true",
                        help="delete each release's venv and wheel after its tests; no pip cache")
    parser.add_argument("--setup-only", action="store_true", help="make the venvs, run nothing")
    parser.add_argument("--list", action="store_true", help="print the releases and the Pythons found")
    parser.add_argument("rest", nargs=argparse.REMAINDER, help="-- then run.py arguments and test files")
    args = parser.parse_args(argv[1:])
    rest = args.rest[1:] if args.rest[:1] == ["--"] else args.rest
    build = os.path.abspath(args.build)
    rows = [r for r in support.blender_pythons() if r[2]]
    if args.only:
        wanted = args.only.split(",")
        rows = [r for r in rows if r[0] in wanted or r[2] in wanted]
    if args.list:
        for blender, python, bpy, note in rows:
            print("%-6s bpy %-8s Python %-5s %s" % (blender, bpy, python, find_python(python) or "NOT FOUND"))
        return 0
    results = []
    builder = extension_builder()
    keep = builder[2] if builder else None  # the extension builder's venv stays for the zips of the platform tests

    # The next release's venv is made (its wheel downloaded and installed) while the tests of this one run: the
    # download waits on the network and the tests on Blender, so the two overlap (at most two venvs on disk).
    def prepare(row):
        logs = []
        try:
            return ensure_venv(build, row[2], row[1], log=logs.append, cache=not args.prune), logs
        except (LookupError, subprocess.CalledProcessError, OSError) as e:
            return e, logs

    with concurrent.futures.ThreadPoolExecutor(max_workers=1) as pool:
        pending = pool.submit(prepare, rows[0]) if rows else None
        for k, (blender, python, bpy, note) in enumerate(rows):
            made, logs = pending.result()
            pending = pool.submit(prepare, rows[k + 1]) if k + 1 < len(rows) else None
            for line in logs:
                print(line, flush=True)
            if isinstance(made, LookupError):
                print("SKIP bpy %s: %s" % (bpy, made), flush=True)
                results.append((bpy, "skipped"))
            elif isinstance(made, Exception):  # the venv or its wheel could not be made
                print("FAIL bpy %s: making its venv failed: %s" % (bpy, made), flush=True)
                results.append((bpy, "FAILED: no venv (%s)" % made))
            elif args.setup_only:
                results.append((bpy, "ready"))
            else:
                results.append((bpy, run_release(args, build, keep, rest, blender, python, bpy, made)))
    for bpy, result in results:
        print("bpy %-8s %s" % (bpy, result))
    return 1 if any(r.startswith("FAILED") for _, r in results) else 0


def run_release(args, build, keep, rest, blender, python, bpy, py):
    """Runs the tests of one release on its venv's python `py`; returns the result line."""
    print("=== bpy %s (Blender %s, Python %s)" % (bpy, blender, python), flush=True)
    start = time.time()
    proc = subprocess.Popen([sys.executable, os.path.join(HERE, "run.py"), "--bpy",
                             os.path.dirname(os.path.dirname(py))] + rest,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, errors="replace")
    ran = skipped = 0
    for line in proc.stdout:  # echoed; the per-file summaries counted (run.py: "ok   FILE (...) Ran N tests")
        sys.stdout.write(line)
        m = re.match(r"^ok   \S+ \(.*?\) Ran (\d+) tests?", line.rstrip())
        if m:
            ran += int(m.group(1))
            n = re.search(r"OK \(.*?skipped=(\d+)", line)  # run.py then appends the reasons
            skipped += int(n.group(1)) if n else 0
    sys.stdout.flush()
    rc = proc.wait()
    if args.prune and bpy != keep:
        prune(build, bpy)
    return "%s in %.0f s (%d tests in passing files, %d of them skipped)" % (
        "passed" if rc == 0 else "FAILED", time.time() - start, ran, skipped)

if __name__ == "__main__":
    sys.exit(main(sys.argv))

#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Runs every blender_tests/test_*.py in its own `blender --background --factory-startup` process, two files at a
time (--jobs).

A file fails if Blender exits non-zero (--python-exit-code 1 turns an uncaught exception into exit 1; the
tests themselves exit 1 when a unittest fails) or if "Traceback" appears anywhere in its output (errors
printed from handlers or timers do not change the exit code), or if it runs longer than --timeout seconds
(default 900; files take 1-60 s here): its Blender and everything it started are then killed and the output so far
is shown, so a test stuck waiting fails by name instead of holding the run.

Hermetic: each Blender gets its own temporary user folders and HOME (blender_test_support.hermetic_env), so
it never reads or writes the machine user's Blender settings, add-ons or extensions. To prove it, the run
pretends to be a machine user who already installed Coverbal (blender_tests/decoys.py): decoy add-ons, an
extension and a startup script are planted in a fake HOME, a probe Blender started as that user must find
them, and the suite runs with HOME pointing there; the run fails if any decoy was imported or run, or if
anything below the decoy folders changed. --no-decoys skips this.

--bpy VENV runs the files on PyPI's bpy (Blender as a Python module) installed in that venv instead: a
`blender` wrapper in the run's temporary folder execs VENV/bin/python blender_tests/bpy_blender.py, which plays
Blender's command line, so every file (and every Blender a test starts) runs the same way
(blender_tests/bpy_matrix.py makes the venvs and runs the matrix).

Environment: COVERBAL_MODULE_DIR (the folder holding _coverbal*.so), COVERBAL_SHARED_DATA (../shared/data),
BLENDER (the blender executable, default `blender`; --blender overrides it).
Usage: run.py [--blender PATH | --bpy VENV] [--jobs N] [--timeout S] [--no-decoys] [--keep-temp] [FILE...]
"""
import argparse
import concurrent.futures
import glob
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
import blender_test_support as support  # noqa: E402
import decoys  # noqa: E402


def blender_versions(blender):
    """('3.4', '3.11'): Blender's version folder name and its Python's major.minor."""
    code = "import bpy, sys; print('VERSIONS %d.%d %d.%d' % (bpy.app.version[:2] + sys.version_info[:2]))"
    with tempfile.TemporaryDirectory(prefix="coverbal_version_") as tmp:
        out = subprocess.run([blender, "--background", "--factory-startup", "--python-expr", code],
                             env=support.hermetic_env(tmp), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             text=True, errors="replace", timeout=120).stdout
    m = re.search(r"^VERSIONS (\d+\.\d+) (\d+\.\d+)$", out, re.M)
    if not m:
        raise SystemExit("cannot read the version of %s:\n%s" % (blender, out[-2000:]))
    return m.group(1), m.group(2)


def plant_decoys(blender, home, runs_startup_scripts=True):
    """Plants the decoys and checks that a Blender started as that user finds them; returns what to compare.
    runs_startup_scripts=False for PyPI's bpy module, which never runs a user's scripts/startup (only Blender's
    own): there the startup decoy cannot be shown to be reachable, the add-on and extension decoys still are."""
    version, python = blender_versions(blender)
    decoys.plant(home, version, python)
    with tempfile.NamedTemporaryFile("w", suffix=".py", delete=False) as fh:
        fh.write(decoys.PROBE_SCRIPT)
        probe = fh.name
    try:
        # Without --factory-startup: that is how the user starts Blender (user startup scripts run then).
        out = subprocess.run([blender, "--background", "--python", probe],
                             env=decoys.probe_env(os.environ, home), stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, errors="replace", timeout=120).stdout
    finally:
        os.remove(probe)
    addon = os.path.join(home, ".config", "blender", version, "scripts", "addons", "coverbal", "__init__.py")
    found = "COVERBAL_DECOY_PROBE addon " + addon in out
    ran = "startup.txt" in decoys.markers(home) or not runs_startup_scripts
    if not (found and ran):
        raise SystemExit("decoy check is void: a Blender started as the fake user %s (found the add-on: %s, ran "
                         "the startup script: %s)\n%s" % (home, found, ran, out[-3000:]))
    decoys.clear_markers(home)
    roots = decoys.decoy_roots(home, version, python)
    print("decoys planted in %s (Blender %s finds them when started as that user)" % (home, version))
    return roots, decoys.snapshot(roots)


def bpy_wrapper(venv, folder):
    """An executable `blender` in folder that runs the bpy module of venv like Blender (bpy_blender.py)."""
    python = os.path.join(venv, "bin", "python")
    if not os.path.exists(python):
        raise SystemExit("no bpy venv at %s (blender_tests/bpy_matrix.py --setup-only makes it)" % venv)
    path = os.path.join(folder, "blender")
    with open(path, "w") as fh:
        fh.write('#!/bin/sh\nCOVERBAL_BPY_BINARY="$0" exec %s %s "$@"\n'
                 % (shlex.quote(python), shlex.quote(os.path.join(HERE, "bpy_blender.py"))))
    os.chmod(path, 0o755)
    return path


def marker_lines(home):
    return [line for lines in decoys.markers(home).values() for line in lines]


def within(path, folder):
    """path is folder or below it (a test's inner Blenders get hermetic folders below the file's own)."""
    return path == folder or path.startswith(folder.rstrip(os.sep) + os.sep)


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--blender", default=os.environ.get("BLENDER", "blender"))
    parser.add_argument("--bpy", metavar="VENV", help="run on the bpy module installed in this venv")
    parser.add_argument("--no-decoys", action="store_true", help="do not plant the decoy user installation")
    parser.add_argument("--keep-temp", action="store_true", help="keep the temporary folders (printed)")
    parser.add_argument("--jobs", type=int, default=int(os.environ.get("COVERBAL_BLENDER_JOBS", min(2, os.cpu_count() or 1))),
                        help="files run at a time (default: COVERBAL_BLENDER_JOBS, else 2 or the CPU count if fewer)")
    parser.add_argument("--timeout", type=float, default=900.0,
                        help="seconds a file may run before its Blender is killed and the file fails (default 900)")
    parser.add_argument("files", nargs="*")
    args = parser.parse_args(argv[1:])
    blender = shutil.which(args.blender) or args.blender
    files = args.files or sorted(glob.glob(os.path.join(HERE, "test_*.py")))

    base = dict(os.environ)
    base.setdefault("COVERBAL_MODULE_DIR", os.path.join(ROOT, "build", "native"))
    base.setdefault("COVERBAL_SHARED_DATA", os.path.join(os.path.dirname(ROOT), "shared", "data"))
    base.setdefault("COVERBAL_ADDON_DIR", os.path.join(ROOT, "addon"))
    for var in ("COVERBAL_MODULE_DIR", "COVERBAL_SHARED_DATA", "COVERBAL_ADDON_DIR"):
        base[var] = os.path.abspath(base[var])

    temp = tempfile.mkdtemp(prefix="coverbal_blender_tests_")
    if args.bpy:
        blender = bpy_wrapper(os.path.abspath(args.bpy), temp)
    home = None
    if not args.no_decoys:
        home = os.path.join(temp, "machine_user")
        roots, before = plant_decoys(blender, home, runs_startup_scripts=not args.bpy)
        base = dict(base, HOME=home)  # the suite runs "as" the user who installed Coverbal
        for var in [v for v in base if v.startswith(("BLENDER_USER_", "XDG_"))]:
            del base[var]

    def run_file(n, path):
        name = os.path.basename(path)
        env = support.hermetic_env(os.path.join(temp, "run%02d_%s" % (n, os.path.splitext(name)[0])), base)
        env["TMPDIR"] = os.path.join(env[support.HERMETIC_ROOT_VAR], "tmp")
        os.makedirs(env["TMPDIR"])
        cmd = [blender, "--background", "--factory-startup", "--python-exit-code", "1", "--python",
               os.path.abspath(path)]
        start = time.time()
        # A session of its own, so that a timeout kills what the Blender started too (a windowed Blender, xvfb).
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                errors="replace", start_new_session=True)
        timed_out = False
        try:
            out, _ = proc.communicate(timeout=args.timeout)
        except subprocess.TimeoutExpired:
            timed_out = True
            os.killpg(proc.pid, signal.SIGKILL)
            out, _ = proc.communicate()
        return (subprocess.CompletedProcess(cmd, proc.returncode, out), time.time() - start,
                env[support.HERMETIC_ROOT_VAR], timed_out)

    passed, failed = 0, []
    jobs = max(1, min(args.jobs, len(files)))
    try:
        # Files run `jobs` at a time, each in its own folders (the tests wait for states, never for time, so they
        # hold beside each other); their reports print as they finish.
        with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
            running = {pool.submit(run_file, n, path): path for n, path in enumerate(files)}
            for future in concurrent.futures.as_completed(running):
                name = os.path.basename(running[future])
                proc, seconds, run_root, timed_out = future.result()
                out = proc.stdout
                problems = []
                if timed_out:
                    problems.append("still running after %g s: killed (--timeout)" % args.timeout)
                elif proc.returncode != 0:
                    problems.append(f"exit code {proc.returncode}")
                if "Traceback" in out:
                    problems.append("a Python traceback in Blender's output")
                if home is not None:  # each decoy's line names the run folder of the Blender that used it
                    hits = [line for line in marker_lines(home) if within(line.rsplit(" in ", 1)[-1], run_root)]
                    if hits:
                        problems.append("the machine user's decoy Coverbal was used: %s" % hits)
                if problems:
                    failed.append(name)
                    print(f"FAIL {name} ({seconds:.1f} s): {', '.join(problems)}\n{out}", flush=True)
                else:
                    passed += 1
                    summary = [line for line in out.splitlines() if line.startswith(("Ran ", "OK", "SKIP", "skipped"))]
                    # unittest's verbose lines "test (module.Class) ... skipped 'why'": the reasons, so that a log
                    # says why a test did not run on that machine.
                    summary += ["skipped %s: %s" % (line.split(" ", 1)[0], line.split(" ... skipped ", 1)[1])
                                for line in out.splitlines() if " ... skipped " in line]
                    print(f"ok   {name} ({seconds:.1f} s) {' | '.join(summary)}", flush=True)
        if home is not None:
            # A decoy line of no run of ours (a Blender that lost its run folder's variable) fails the run as a whole.
            stray = [line for line in marker_lines(home) if not within(line.rsplit(" in ", 1)[-1], temp)]
            if stray:
                failed.append("decoys")
                print("FAIL the machine user's decoy Coverbal was used outside the test runs: %s" % stray)
            changed = decoys.changes(before, decoys.snapshot(roots))
            if changed:
                failed.append("decoys")
                print("FAIL the machine user's Blender folders changed during the run:\n  " + "\n  ".join(changed))
            else:
                print("ok   the machine user's decoy Coverbal was never imported and its folders are unchanged")
    finally:
        if args.keep_temp:
            print("temporary folders kept in " + temp)
        else:
            shutil.rmtree(temp, ignore_errors=True)
    print(f"blender tests: {passed} passed, {len(failed)} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

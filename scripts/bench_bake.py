#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Throughput of `coverbal bake` (docs/batch.md, "Throughput"): shots per minute for --jobs 1, 2 and 4, and where
a shot's time goes (Blender start, add-on start, model load, opening the file, planning (audio decoding),
generation, key writing, saving). A benchmark, not a test: it prints figures and checks nothing but that every
shot baked.

  python3 scripts/bench_bake.py [--shots 12] [--seconds 8] [--jobs 1,2,4] [--model MODEL] [--blender PATH]
                                [--build DIR] [--keep DIR]

Shots are made like the farm tests' (scripts/tests/farm_make_scenes.py: an armature of the training skeleton and
SECONDS of assets/speech/jfk.flac, linked with the add-on's Link operator). Every Blender runs with its own
temporary user folders. The cost split comes from one Blender running the add-on's batch driver over the same
shots with timers around its steps (this file, run inside Blender with --inside).
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
T0_VAR = "COVERBAL_BENCH_T0"
MODEL_VAR = "COVERBAL_BENCH_MODEL"


# ---- inside Blender: the cost split -------------------------------------------------------------------------

def inside(argv):
    """Bakes the shots with the driver's process_file, timing each step; prints one JSON line."""
    entered = time.time()
    started = float(os.environ.get(T0_VAR, entered))
    import bpy  # noqa: F401
    t = time.perf_counter()
    sys.path.insert(0, os.environ["COVERBAL_ADDON_DIR"])
    from coverbal.blender import batch, linkbake
    from coverbal.core import batch as core, models
    batch._register()
    from coverbal.core import native
    native.load()
    addon_s = time.perf_counter() - t
    out_dir, shots = argv[0], argv[1:]
    spent = {"open": 0.0, "plan": 0.0, "generate": 0.0, "model_load": 0.0, "keys": 0.0, "save": 0.0}
    loads = []

    def timed(module, name, key):
        original = getattr(module, name)

        def wrapper(*a, **k):
            t0 = time.perf_counter()
            try:
                return original(*a, **k)
            finally:
                dt = time.perf_counter() - t0
                spent[key] += dt
                if key == "model_load":
                    loads.append(dt)
        setattr(module, name, wrapper)

    timed(batch, "_open", "open")
    timed(linkbake, "plan_links", "plan")
    timed(linkbake, "generate_plans", "generate")
    timed(models, "load_model", "model_load")
    timed(linkbake, "apply_generated", "keys")
    timed(batch, "_save_atomically", "save")
    model = os.environ.get(MODEL_VAR)
    options = core.parse_args(["--output-dir", out_dir, "--force"] + (["--model", model] if model else []))
    t = time.perf_counter()
    statuses = []
    for i, shot in enumerate(shots):
        output = core.output_path(shot, out_dir)
        statuses.append(batch.process_file(shot, output, core.temp_path(output, "bench-%d" % i), options)["status"])
    total = time.perf_counter() - t
    spent["generate"] -= spent["model_load"]  # the model is loaded inside the generation step
    print("BENCH_SPLIT " + json.dumps({"blender_start_s": entered - started, "addon_start_s": addon_s,
                                       "shots": len(shots), "statuses": statuses, "total_s": total,
                                       "model_loads_s": loads, "spent_s": spent}), flush=True)


# ---- outside: shots, throughput, the table ------------------------------------------------------------------

def run_bake(coverbal, shots, out_dir, jobs, env, blender, model):
    report = out_dir + ".json"
    cmd = [coverbal, "bake"] + shots + ["--output-dir", out_dir, "--jobs", str(jobs), "--report", report,
                                        "--blender", blender, "--force", "--progress", "none"]
    if model:
        cmd += ["--model", model]
    t = time.perf_counter()
    proc = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True)
    wall = time.perf_counter() - t
    with open(report) as fh:
        r = json.load(fh)
    if proc.returncode != 0 or r["summary"]["ok"] != len(shots):
        raise SystemExit("coverbal bake --jobs %d failed (exit %d):\n%s" % (jobs, proc.returncode, proc.stdout[-3000:]))
    return wall, r


def split(blender, shots, out_dir, env, model):
    env = dict(env, **{MODEL_VAR: os.path.abspath(model) if model else ""})
    argv = [blender, "-b", "--factory-startup", "--python-exit-code", "1", "--python", os.path.abspath(__file__),
            "--", "--inside", out_dir] + shots
    env[T0_VAR] = repr(time.time())
    t = time.perf_counter()
    proc = subprocess.run(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True)
    wall = time.perf_counter() - t
    lines = [line for line in proc.stdout.splitlines() if line.startswith("BENCH_SPLIT ")]
    if proc.returncode != 0 or not lines:
        raise SystemExit("the cost split run failed (exit %d):\n%s" % (proc.returncode, proc.stdout[-3000:]))
    data = json.loads(lines[-1][len("BENCH_SPLIT "):])
    data["process_wall_s"] = wall
    return data


def main(argv):
    if "--inside" in argv:
        return inside(argv[argv.index("--inside") + 1:])
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--shots", type=int, default=12)
    ap.add_argument("--seconds", type=float, default=8.0, help="speech per shot (at most 11 s)")
    ap.add_argument("--jobs", default="1,2,4")
    ap.add_argument("--model", help="model for every link (default: each link's own, the bundled demo model)")
    ap.add_argument("--blender", default=os.environ.get("BLENDER") or shutil.which("blender") or "blender")
    ap.add_argument("--build", help="CMake build folder (default: as scripts/repo.py finds the module)")
    ap.add_argument("--keep", help="make the shots and outputs here and keep them")
    args = ap.parse_args(argv)
    sys.path.insert(0, HERE)
    sys.path.insert(0, os.path.join(HERE, "tests"))
    import repo
    if args.build:
        os.environ["COVERBAL_MODULE_DIR"] = repo.module_dir(args.build)
    import farm_support as fs
    coverbal = os.path.join(repo.module_dir(args.build), "coverbal")
    work = os.path.abspath(args.keep) if args.keep else tempfile.mkdtemp(prefix="coverbal_bench_bake_")
    try:
        shots = fs.make_shots(os.path.join(work, "shots"), ["shot%02d:%g" % (i, args.seconds)
                                                            for i in range(args.shots)], os.path.join(work, "env_make"))
        env = fs.hermetic_env(os.path.join(work, "env_bake"))
        env["COVERBAL_ADDON_DIR"] = repo.ADDON
        cores = len(os.sched_getaffinity(0))
        print("coverbal bake throughput: %d shots of %g s speech (%d frames at 24 fps), %d cores, Blender %s"
              % (args.shots, args.seconds, int(round(args.seconds * 24)), cores, args.blender))
        rows = []
        for jobs in [int(j) for j in args.jobs.split(",")]:
            wall, r = run_bake(coverbal, shots, os.path.join(work, "out_jobs%d" % jobs), jobs, env, args.blender,
                               args.model)
            file_s = sum(f["seconds"] for f in r["files"]) / len(r["files"])
            rows.append((jobs, wall, 60.0 * len(shots) / wall, file_s))
            print("  --jobs %d: %6.1f s wall, %5.1f shots/min, %.2f s per shot inside its Blender"
                  % (jobs, wall, 60.0 * len(shots) / wall, file_s), flush=True)
        d = split(args.blender, shots, os.path.join(work, "out_split"), env, args.model)
        n = d["shots"]
        s = d["spent_s"]
        loads = d["model_loads_s"]
        print("cost split (one Blender, %d shots one after another, %.1f s wall):" % (n, d["process_wall_s"]))
        print("  once per Blender process: start %.2f s, add-on and native module %.2f s, model load %.3f s"
              % (d["blender_start_s"], d["addon_start_s"], loads[0] if loads else 0.0))
        print("  per shot:  open %.3f s, plan (audio decoding) %.3f s, generation %.3f s, key writing %.3f s, "
              "save %.3f s; model cache hits %.4f s each" % (s["open"] / n, s["plan"] / n, s["generate"] / n,
                                                              s["keys"] / n, s["save"] / n,
                                                              (sum(loads[1:]) / max(1, len(loads) - 1))))
        other = d["total_s"] - sum(s.values())
        print("  per shot, the rest (up-to-date bookkeeping, hashing, records): %.3f s" % (other / n))
        print(json.dumps({"throughput": [{"jobs": j, "wall_s": round(w, 2), "shots_per_min": round(spm, 1),
                                          "file_s": round(f, 3)} for j, w, spm, f in rows], "split": d}))
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    if "--" in sys.argv and "--inside" in sys.argv:  # run by Blender: bench_bake.py -- --inside OUT SHOT ...
        sys.exit(inside(sys.argv[sys.argv.index("--inside") + 1:]))
    sys.exit(main(sys.argv[1:]))

#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Performance benchmarks, each printed beside a baseline measured in the same run (the machine is shared,
so only same-run ratios are comparable between runs):

1. generation real-time factor (speech seconds per wall second) of _coverbal.generate on a held-out take,
   and its ratio to the speech-feature extraction alone (compute_features, the floor of any speech-driven
   system); and the speech half as a stream (stream_speech_labels, each preset): its compute per label (the
   live budget is 1 ms per output frame) and its ratio to the same features; and the live session (StreamSession,
   speech pushed 10 ms at a time): compute per 30 fps pose and per push (p50 / p99 / max; the budget is p99 <= 5 ms);
2. training time (train_model: GPDM + predictors + CRF) vs data length (excerpts of one take), as a ratio to
   the shortest excerpt, with the log-log slope;
3. GPDM evaluation time vs N beside the dense-Cholesky floor (dpotrf + dpotri on the N x N kernel), from the
   Google Benchmark bench_gp_evaluation (ratio = evaluation / floor);
4. bake time in Blender: the add-on's bake_bvh of a generated take onto an armature of the training skeleton,
   as a ratio to writing the same number of keys raw (keyframe_points.add + foreach_set, 7 channels per bone).
   Blender's own BVH importer would be the natural baseline but fails in Debian's Blender 3.4 with Python 3.11
   (io_anim_bvh opens the file with mode 'rU').

5. live output pacing: `coverbal stream --realtime` on jfk.flac with the demo model (and --model's where it is
   another), idle and under 2x load (twice as many busy processes
   as CPUs): how late its 30 fps poses were sent and how far their intervals were off (the sender's own figures, at
   the priority it was granted; run as root, also as an ordinary user, without real-time scheduling), and the
   intervals as a reader at normal priority receives them.

Usage: python3 scripts/bench.py [--model out/eval/model_001_Neutral_0.cvb] [--skip train,gp,blender,pacing]
Module: as scripts/repo.py finds it (--build DIR, COVERBAL_MODULE_DIR, or build/native of this checkout); bench
binary: <module dir>/bench/. Outputs go to out/bench/ (temporary excerpts of the shared data are deleted
afterwards; ZEGGS is CC BY-NC-ND).
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
import wave

import numpy as np

import repo
from eval.audio import read_audio_mono

ROOT = repo.ROOT


def gpdm_config(cb, inducing, iterations):
    return cb.GpdmConfig(latent_dim=9, inducing_points=inducing, lbfgs=cb.LbfgsParams(max_iterations=iterations))


def timed(fn, *a, **kw):
    t = time.perf_counter()
    r = fn(*a, **kw)
    return r, time.perf_counter() - t


def write_excerpt(cb, bvh, wav, seconds, out_dir):
    """BVH + WAV of the first `seconds` of a take, in out_dir (temporary)."""
    motion = cb.read_bvh(bvh)
    motion.channels = np.ascontiguousarray(motion.channels[:int(round(seconds * motion.fps))])
    b = os.path.join(out_dir, f"excerpt_{seconds:g}.bvh")
    w = os.path.join(out_dir, f"excerpt_{seconds:g}.wav")
    cb.write_bvh(b, motion)
    with wave.open(wav, "rb") as w_in, wave.open(w, "wb") as w_out:
        w_out.setparams(w_in.getparams())
        w_out.writeframes(w_in.readframes(int(seconds * w_in.getframerate())))
    return b, w


def bench_generation(cb, model, wav):
    duration = wave.open(wav, "rb").getnframes() / wave.open(wav, "rb").getframerate()
    cb.compute_features(wav, model.fps)  # warm the file cache
    _, t_feat = timed(cb.compute_features, wav, model.fps)
    _, t_gen = timed(cb.generate, model, wav, fps=30.0, seed=0)
    print("\n== 1. generation real-time factor (%s, %.1f s of speech, output 30 fps)" % (os.path.basename(wav), duration))
    print("%-28s %9s %10s" % ("", "seconds", "RTF (x)"))
    print("%-28s %9.2f %10.1f" % ("features only (baseline)", t_feat, duration / t_feat))
    print("%-28s %9.2f %10.1f" % ("generate (features->motion)", t_gen, duration / t_gen))
    print("ratio generate / features: %.2f" % (t_gen / t_feat))
    streams = {}
    for preset in cb.STREAM_PRESETS:
        got, t = timed(cb.stream_speech_labels, model, wav, preset=preset)
        frames = len(got["labels"])
        streams[preset] = {"seconds": t, "frames": frames, "ms_per_label": 1000 * t / frames}
        print("%-28s %9.2f %10.1f   %.3f ms per label (%d labels), %.2f x the features' time" % (
            "stream labels, " + preset, t, duration / t, 1000 * t / frames, frames, t / t_feat))
    sessions = {}
    samples, rate = read_audio_mono(wav)
    samples = samples.astype(np.float32)
    chunk = int(round(rate / 100))  # 10 ms pushes, as a sound device delivers them
    for preset in cb.STREAM_PRESETS:
        session = cb.StreamSession(model, preset=preset, fps=30.0)
        pushes, poses = [], 0
        for i in range(0, len(samples), chunk):
            t0 = time.perf_counter()
            out = session.push(samples[i:i + chunk], rate)
            pushes.append(time.perf_counter() - t0)
            poses += len(out["frames"])
        t0 = time.perf_counter()
        poses += len(session.flush()["frames"])
        pushes.append(time.perf_counter() - t0)
        total = float(np.sum(pushes))
        ms = np.asarray(pushes) * 1000
        sessions[preset] = {"seconds": total, "poses": poses, "ms_per_pose": 1000 * total / poses,
                            "push_ms_p50": float(np.percentile(ms, 50)), "push_ms_p99": float(np.percentile(ms, 99)),
                            "push_ms_max": float(ms.max())}
        print("%-28s %9.2f %10.1f   %.3f ms per 30 fps pose (%d), 10 ms pushes: p50 %.3f / p99 %.3f / max %.2f ms;"
              " %.2f x the features' time" % ("live session, " + preset, total, duration / total, 1000 * total / poses,
                                             poses, np.percentile(ms, 50), np.percentile(ms, 99),
                                             ms.max(), total / t_feat))
    return {"duration_s": duration, "features_s": t_feat, "generate_s": t_gen, "stream_labels": streams,
            "sessions": sessions}


def bench_training(cb, bvh, wav, out_dir, lengths, inducing, iterations):
    print("\n== 2. training time vs data length (%s excerpts; sparse M = %d, %d GPDM iterations, CRF defaults)"
          % (os.path.basename(bvh), inducing, iterations))
    rows = []
    for s in lengths:
        b, w = write_excerpt(cb, bvh, wav, s, out_dir)
        m, t = timed(cb.train_model, [(b, w)], gpdm=gpdm_config(cb, inducing, iterations))
        tm = json.loads(m.provenance_json).get("timings", {})
        rows.append((s, t, tm.get("gpdm_seconds", float("nan")), tm.get("gpdm_iterations", -1),
                     tm.get("predictor_seconds", float("nan")), tm.get("crf_seconds", float("nan"))))
        os.remove(b)
        os.remove(w)
    print("%8s %9s %10s %7s %12s %8s %12s %14s" % ("data_s", "train_s", "gpdm_s", "iters", "predictors_s", "crf_s",
                                                  "train_s/s", "ratio vs first"))
    for s, t, g, it, p, c in rows:
        print("%8.0f %9.1f %10.1f %7d %12.1f %8.1f %12.2f %14.2f" % (s, t, g, it, p, c, t / s, t / rows[0][1]))
    slope = np.polyfit(np.log([r[0] for r in rows]), np.log([r[1] for r in rows]), 1)[0]
    print("log-log slope (time ~ length^k): k = %.2f" % slope)
    return {"rows": rows, "slope": float(slope)}


def bench_gp(module_dir, max_n):
    exe = os.path.join(module_dir, "bench", "bench_gp_evaluation")
    print("\n== 3. GPDM objective evaluation vs N beside the dense-Cholesky floor (bench_gp_evaluation, N <= %d)" % max_n)
    if not os.path.exists(exe):
        print("skipped: %s not built (cmake --build <build> --target bench_gp_evaluation)" % exe)
        return None
    ns = [n for n in (500, 1000, 2000, 3000, 4000) if n <= max_n]
    filt = "BM_GpdmEvaluation/(%s)/" % "|".join(map(str, ns))
    env = dict(os.environ, COVERBAL_BLAS_THREADS="2", OPENBLAS_NUM_THREADS="2")
    r = subprocess.run([exe, "--benchmark_format=json", "--benchmark_filter=" + filt], env=env,
                       stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, check=True)
    d = json.loads(r.stdout)
    print("%6s %10s %10s %7s" % ("N", "floor_s", "eval_s", "ratio"))
    out = []
    for b in d["benchmarks"]:
        n = int(b["name"].split("/")[1])
        out.append((n, b["floor_s"], b["eval_s"], b["ratio"]))
        print("%6d %10.3f %10.3f %7.2f" % out[-1])
    return out


BLENDER_SCRIPT = r'''
import os, sys, time
sys.path.insert(0, os.environ["COVERBAL_ADDON_DIR"])
sys.path.insert(0, os.environ["COVERBAL_MODULE_DIR"])
import bpy
import numpy as np
import _coverbal
import coverbal
from coverbal.core import retarget
bvh = os.environ["BENCH_BVH"]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.context.scene.render.fps = 30
coverbal.register()
# the target: an armature with the training skeleton's names and rest pose (bones along the offsets)
motion = _coverbal.read_bvh(bvh)
keep = [j for j, e in enumerate(motion.end_site) if not e]
names = [motion.joint_names[j] for j in keep]
parents = [keep.index(motion.parents[j]) if motion.parents[j] >= 0 else -1 for j in keep]
rest = retarget.source_skeleton_from_bvh(names, parents, np.asarray(motion.offsets)[keep])
data = bpy.data.armatures.new("Speaker")
obj = bpy.data.objects.new("Speaker", data)
bpy.context.scene.collection.objects.link(obj)
bpy.context.view_layer.objects.active = obj
bpy.ops.object.mode_set(mode='EDIT')
for j, n in enumerate(names):
    eb = data.edit_bones.new(n)
    eb.head = rest.rest_positions[j]
    kids = [c for c, p in enumerate(parents) if p == j and np.linalg.norm(rest.rest_positions[c] - rest.rest_positions[j]) > 1e-6]
    eb.tail = rest.rest_positions[kids[0]] if kids else rest.rest_positions[j] + np.array([0, 0, 0.09])
    if parents[j] >= 0:
        eb.parent = data.edit_bones[names[parents[j]]]
bpy.ops.object.mode_set(mode='OBJECT')
F = motion.frames
# baseline: writing the same amount of keys raw (every bone: 4 quaternion channels + 3 location, F keys)
t = time.perf_counter()
act = bpy.data.actions.new("RawKeys")
co = np.empty(2 * F, dtype=np.float32)
co[0::2] = np.arange(1, F + 1)
co[1::2] = 0.0
for n in names:
    for path, count in (("rotation_quaternion", 4), ("location", 3)):
        for i in range(count):
            fc = act.fcurves.new('pose.bones["%s"].%s' % (n, path), index=i, action_group=n)
            fc.keyframe_points.add(F)
            fc.keyframe_points.foreach_set("co", co)
            fc.update()
t_raw = time.perf_counter() - t
bpy.context.view_layer.objects.active = obj
t = time.perf_counter()
r = bpy.ops.coverbal.bake_bvh(filepath=bvh)
t_bake = time.perf_counter() - t
print("BENCH_RESULT", t_raw, t_bake, r)
'''


def bench_blender(cb, model, wav, out_dir, seconds, build):
    print("\n== 4. bake time in Blender (%.0f s generated take at 30 fps)" % seconds)
    blender = shutil.which("blender")
    if blender is None:
        print("skipped: blender not found")
        return None
    g = cb.generate(model, wav, fps=30.0, seed=0)
    m = g["motion"]
    m.channels = np.ascontiguousarray(m.channels[:int(seconds * 30)])
    bvh = os.path.join(out_dir, "generated.bvh")
    cb.write_bvh(bvh, m)
    script = os.path.join(out_dir, "bake_bench_blender.py")
    with open(script, "w") as f:
        f.write(BLENDER_SCRIPT)
    env = dict(os.environ, COVERBAL_ADDON_DIR=repo.ADDON, BENCH_BVH=bvh, COVERBAL_MODULE_DIR=repo.module_dir(build))
    r = subprocess.run([blender, "--background", "--factory-startup", "--python-exit-code", "1", "--python", script],
                       env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    line = next((l for l in r.stdout.splitlines() if l.startswith("BENCH_RESULT")), None)
    if r.returncode != 0 or line is None or "FINISHED" not in line:
        tail = "\n".join(r.stdout.splitlines()[-8:])
        print("skipped: the add-on bake did not finish (exit %d):\n%s" % (r.returncode, tail))
        return None
    _, t_raw, t_bake = line.split()[:3]
    t_raw, t_bake = float(t_raw), float(t_bake)
    print("%-40s %9s" % ("", "seconds"))
    print("%-40s %9.3f" % ("raw keys, same count (baseline)", t_raw))
    print("%-40s %9.3f" % ("coverbal.bake_bvh (read, retarget, keys)", t_bake))
    print("ratio bake / raw keys: %.2f; bake real-time factor %.1f x" % (t_bake / t_raw, seconds / t_bake))
    return {"raw_keys_s": t_raw, "bake_s": t_bake}


def _arrivals(cmd):
    """Arrival times (s, monotonic) of each line a command writes to stdout, read as it comes, and its stderr."""
    times = []
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    for _ in proc.stdout:
        times.append(time.monotonic())
    err = proc.stderr.read().decode()
    if proc.wait() != 0:
        raise RuntimeError("%s failed: %s" % (" ".join(cmd), err[-1000:]))
    return np.asarray(times), err


PACED_LINE = re.compile(r"frames paced \((?P<priority>.*)\): sent late by (?P<p50>[\d.]+) ms median, "
                        r"(?P<p99>[\d.]+) ms p99, (?P<max>[\d.]+) ms at most; interval off by (?P<ip99>[\d.]+) ms p99, "
                        r"(?P<imax>[\d.]+) ms at most")


def bench_pacing(module_dir, model_path, speech):
    """`coverbal stream --realtime` (paced output, JSON lines) on a speech file, idle and with twice as many busy
    processes as CPUs (2x load): the intervals between poses as the sender sent them (its own figures, on stderr)
    and as a reader at normal priority receives them (the reader's own waking up included)."""
    exe = os.path.join(module_dir, "coverbal")
    print("\n== 5. live output pacing (coverbal stream --realtime, %s, %s, 30 fps: 33.3 ms apart)"
          % (os.path.basename(model_path), os.path.basename(speech)))
    cmd = [exe, "stream", model_path, "--input", speech, "--realtime"]
    busy_count = 2 * (os.cpu_count() or 1)
    cases = [("idle", 0, []), ("2x load", busy_count, [])]
    # Run as root (real-time scheduling granted), the same again as an ordinary user, who has no right to it unless
    # given one (setpriv: user nobody; the build and the model must be readable to it).
    if os.geteuid() == 0 and shutil.which("setpriv"):
        as_user = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]
        cases += [("idle, user", 0, as_user), ("2x load, user", busy_count, as_user)]
    out = {}
    for name, busy, prefix in cases:
        spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(busy)]
        try:
            t, err = _arrivals(prefix + cmd)
        except RuntimeError as e:
            if not prefix:
                raise
            print("%-14s skipped: as user nobody: %s" % (name, str(e)[-300:]))  # e.g. a build it cannot read
            continue
        finally:
            for p in spinners:
                p.kill()
                p.wait()
        d = np.diff(t) * 1000
        dev = np.abs(d - 1000 / 30)
        sent = PACED_LINE.search(err)
        if sent is None:
            raise RuntimeError("coverbal stream did not report its pacing:\n" + err[-1000:])
        out[name] = {"frames": len(t), "priority": sent["priority"],
                     "sent_late_ms_p50": float(sent["p50"]), "sent_late_ms_p99": float(sent["p99"]),
                     "sent_late_ms_max": float(sent["max"]), "sent_interval_dev_ms_p99": float(sent["ip99"]),
                     "sent_interval_dev_ms_max": float(sent["imax"]),
                     "received_interval_ms_std": float(d.std()), "received_deviation_ms_p99": float(np.percentile(dev, 99)),
                     "received_deviation_ms_max": float(dev.max())}
        print("%-14s %d poses, sender at %s" % (name, len(t), sent["priority"]))
        print("%-14s   sent:     late by %s ms median, %s ms p99, %s ms max; |interval - due| p99 %s ms, max %s ms"
              % ("", sent["p50"], sent["p99"], sent["max"], sent["ip99"], sent["imax"]))
        print("%-14s   received: interval %.2f ms std; |interval - 33.3 ms| p99 %.2f ms, max %.2f ms"
              % ("", d.std(), np.percentile(dev, 99), dev.max()))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=repo.shared_data("zeggs"))
    ap.add_argument("--build", help="CMake build folder holding native/_coverbal*.so (default: see scripts/repo.py)")
    ap.add_argument("--model", default=os.path.join(ROOT, "out", "eval", "model_001_Neutral_0.cvb"),
                    help="model for generation and baking (trained on a 60 s excerpt if missing)")
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "bench"))
    ap.add_argument("--lengths", default="15,30,60", help="training excerpt lengths (s)")
    ap.add_argument("--inducing", type=int, default=100)
    ap.add_argument("--iterations", type=int, default=40)
    ap.add_argument("--gp-max-n", type=int, default=2000)
    ap.add_argument("--bake-seconds", type=float, default=60.0)
    ap.add_argument("--skip", default="", help="comma list of: generate, train, gp, blender, pacing")
    args = ap.parse_args()
    skip = set(filter(None, args.skip.split(",")))
    bvh = os.path.join(args.data, "001_Neutral_0.bvh")
    wav_train = os.path.join(args.data, "001_Neutral_0.wav")
    wav_test = os.path.join(args.data, "003_Neutral_2.wav")
    for f in (bvh, wav_train, wav_test):
        if not os.path.exists(f):
            print("bench: skipped, shared data not found: %s" % f, file=sys.stderr)
            return 0
    os.makedirs(args.out, exist_ok=True)
    cb = repo.load_native(args.build)
    module_dir = repo.module_dir(args.build)
    print("load average at start: %.2f %.2f %.2f; %d CPUs" % (*os.getloadavg(), os.cpu_count()))
    if os.path.exists(args.model):
        model = cb.load_model(args.model)
    else:
        print("(no model at %s: training one on a 60 s excerpt)" % args.model)
        b, w = write_excerpt(cb, bvh, wav_train, 60.0, args.out)
        model = cb.train_model([(b, w)], gpdm=gpdm_config(cb, args.inducing, args.iterations))
        os.remove(b)
        os.remove(w)
    results = {}
    if "generate" not in skip:
        results["generation"] = bench_generation(cb, model, wav_test)
    if "train" not in skip:
        results["training"] = bench_training(cb, bvh, wav_train, args.out, [float(s) for s in args.lengths.split(",")],
                                             args.inducing, args.iterations)
    if "gp" not in skip:
        results["gp"] = bench_gp(module_dir, args.gp_max_n)
    if "blender" not in skip:
        results["blender"] = bench_blender(cb, model, wav_test, args.out, args.bake_seconds, args.build)
    if "pacing" not in skip:
        # The demo model, and the benchmark's model where it is another (a model of one take plans slower: more of its
        # joins are rejected, and a push that rejects them all is the slowest there is).
        speech = os.path.join(repo.ASSETS, "speech", "jfk.flac")
        models = [repo.DEMO_MODEL] + ([args.model] if os.path.exists(args.model) and
                                      os.path.realpath(args.model) != os.path.realpath(repo.DEMO_MODEL) else [])
        results["pacing"] = {os.path.basename(m): bench_pacing(module_dir, m, speech) for m in models}
    print("\nload average at end: %.2f %.2f %.2f" % os.getloadavg())
    with open(os.path.join(args.out, "bench.json"), "w") as f:
        json.dump(results, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

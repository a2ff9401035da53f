#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Full-size GPDM training runs on the real ZEGGS takes (figures for docs/gpdm.md and the issue report).

Reads the takes from ../shared/data/zeggs (never copied into the repository), resamples to --fps, turns
each frame into a pose vector (joint exp maps, root heading removed) and trains a dense or sparse GPDM.
Prints one JSON object with timing, memory, reconstruction error and latent step statistics; optionally
saves the model arrays (+ gesture labels) as an .npz (`coverbal manifold` draws a model file's latent space).

  python3 scripts/train_gpdm_real.py --frames 3000                      # dense, 15 fps
  python3 scripts/train_gpdm_real.py --frames 3000 --dynamics-weight 0  # GPLVM comparison
  python3 scripts/train_gpdm_real.py --frames 3000 --inducing 200       # sparse on the same frames
  python3 scripts/train_gpdm_real.py --frames 20000 --fps 60 --inducing 200   # scale test
  python3 scripts/train_gpdm_real.py --frames 3000 --max-iterations 5000 --relative-decrease 1e-5 \
      --window 10 --max-seconds 600 --profile-scales 1 --snr 1000    # convergence runs (docs/gpdm.md)
  python3 scripts/train_gpdm_real.py --frames 3000 --max-iterations 5000 --max-seconds 600 \
      --validation other-take                                         # held-out early stopping

Validation poses for early stopping never overlap the reported held-out frames: `other-take` spreads them
over the first take the training does not use (002, the motion-only take, at 3000 frames), `between` takes
the poses half-way between consecutive training frames (the source mocap at twice the rate).
"""
import argparse
import json
import os
import resource
import sys
import time

import numpy as np

import repo

TAKES = ["001_Neutral_0.bvh", "003_Neutral_2.bvh", "002_Neutral_1_motion_only.bvh"]


def load_takes(core, data_dir, fps, frames, holdout):
    """Pose vectors [N][D], sequence lengths, per-frame gesture labels (takes in order until `frames`), and
    `holdout` poses following the last training frame (unseen by training) for the held-out error."""
    ys, lengths, labels = [], [], []
    held = np.zeros((0, 0))
    remaining = frames
    for name in TAKES:
        if remaining <= 0:
            break
        motion = core.resample(core.read_bvh(os.path.join(data_dir, name)), fps)
        y, _ = core.pose_vectors(motion)
        lab = np.asarray(core.annotate(motion)["labels"])
        n = min(remaining, y.shape[0])
        if n == remaining and y.shape[0] - n < holdout and len(ys) > 0 and n > holdout:
            n -= holdout  # keep frames after this take's training part for the held-out set
        if n < y.shape[0]:
            held = np.asarray(y)[n:n + holdout]
        ys.append(np.asarray(y)[:n])
        labels.append(lab[:n])
        lengths.append(n)
        remaining -= n
    if remaining > 0:
        print(f"note: only {frames - remaining} frames available at {fps} fps", file=sys.stderr)
    return np.vstack(ys), lengths, np.concatenate(labels), held


def validation_poses(core, data_dir, fps, lengths, kind, count):
    """[count][D] held-out poses for early stopping (see the module docstring)."""
    if kind == "other-take":
        if len(lengths) >= len(TAKES):
            raise SystemExit("--validation other-take: every take is used for training")
        motion = core.resample(core.read_bvh(os.path.join(data_dir, TAKES[len(lengths)])), fps)
        y = np.asarray(core.pose_vectors(motion)[0])
    else:  # between: odd frames at twice the rate lie half-way between training frames
        parts = []
        for name, n in zip(TAKES, lengths):
            y2 = np.asarray(core.pose_vectors(core.resample(core.read_bvh(os.path.join(data_dir, name)), 2 * fps))[0])
            parts.append(y2[1:2 * n - 1:2])
        y = np.vstack(parts)
    rows = np.linspace(0, y.shape[0] - 1, min(count, y.shape[0])).round().astype(int)
    return y[rows]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=repo.shared_data("zeggs"))
    ap.add_argument("--build", help="CMake build folder holding native/_coverbal*.so (default: see scripts/repo.py)")
    ap.add_argument("--fps", type=float, default=15.0)
    ap.add_argument("--frames", type=int, default=3000)
    ap.add_argument("--latent-dim", type=int, default=9)
    ap.add_argument("--dynamics-weight", type=float, default=1.0)
    ap.add_argument("--balanced", action="store_true")
    ap.add_argument("--inducing", type=int, default=0, help="0 = dense GPDM")
    ap.add_argument("--max-iterations", type=int, default=300)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--min-sd", type=float, default=None,
                    help="skip pose dimensions with sd below this (rad; default: the C++ default, 0)")
    ap.add_argument("--relative-decrease", type=float, default=None,
                    help="stop when f fell less than this * |f| over --window iterations (default: the C++ default)")
    ap.add_argument("--window", type=int, default=None, help="iterations of that window")
    ap.add_argument("--history", type=int, default=None, help="L-BFGS memory")
    ap.add_argument("--profile-scales", type=int, default=None, help="1: W in closed form given X (dense)")
    ap.add_argument("--warm-start-stride", type=int, default=None,
                    help="k > 1: train on every k-th frame first, interpolate, refine on all frames (dense)")
    ap.add_argument("--fix-latent-scale", type=int, default=None,
                    help="1: keep the mapping RBF inverse width at 1 (removes the X -> cX degeneracy; dense)")
    ap.add_argument("--snr", type=float, default=None, help="> 0: fixed mapping signal-to-noise ratio (dense)")
    ap.add_argument("--fix-dynamics", type=int, default=None, help="1: dynamics kernel fixed at its start (dense)")
    ap.add_argument("--warm-start-iterations", type=int, default=None, help="iteration cap of the warm start stage")
    ap.add_argument("--max-seconds", type=float, default=None,
                    help="stop training (best point so far) after this many wall seconds, both stages together")
    ap.add_argument("--log-json", help="write the per-iteration log (value, |g|, seconds) to this file")
    ap.add_argument("--save", help="write model arrays + labels to this .npz")
    ap.add_argument("--log-every", type=int, default=10)
    ap.add_argument("--holdout", type=int, default=200, help="unseen frames to project and reconstruct")
    ap.add_argument("--validation", choices=["none", "other-take", "between"], default="none",
                    help="held-out early stopping on these poses (never the --holdout frames)")
    ap.add_argument("--validation-frames", type=int, default=200)
    ap.add_argument("--validation-interval", type=int, default=None, help="iterations between checks")
    ap.add_argument("--patience", type=int, default=None, help="checks without improvement before stopping")
    ap.add_argument("--min-improvement", type=float, default=None, help="relative gain that counts")
    args = ap.parse_args()

    core = repo.load_native(args.build)
    t0 = time.time()
    Y, lengths, labels, held = load_takes(core, args.data, args.fps, args.frames, args.holdout)
    valid = None
    if args.validation != "none":
        valid = validation_poses(core, args.data, args.fps, lengths, args.validation, args.validation_frames)
    load_s = time.time() - t0

    t_train = time.time()

    def on_iteration(d):
        if d["iteration"] % args.log_every == 0:
            print(f"  iter {d['iteration']:4d}  f {d['value']:.6e}  |g| {d['gradient_norm']:.3e}  "
                  f"{d['seconds']:.1f} s", file=sys.stderr, flush=True)
        return args.max_seconds is None or time.time() - t_train < args.max_seconds

    # GpdmConfig: the options given, the C++ defaults otherwise.
    config = core.GpdmConfig(latent_dim=args.latent_dim, dynamics_weight=args.dynamics_weight, balanced=args.balanced,
                             inducing_points=args.inducing, blas_threads=args.threads)
    config.lbfgs.max_iterations = args.max_iterations
    for holder, key, value, convert in (
            (config, "min_dimension_sd", args.min_sd, float), (config.lbfgs, "relative_decrease", args.relative_decrease, float),
            (config.lbfgs, "past", args.window, int), (config.lbfgs, "history", args.history, int),
            (config, "warm_start_stride", args.warm_start_stride, int),
            (config, "warm_start_iterations", args.warm_start_iterations, int),
            (config, "profile_scales", args.profile_scales, bool), (config, "mapping_snr", args.snr, float),
            (config, "fix_dynamics_kernel", args.fix_dynamics, bool), (config, "fix_latent_scale", args.fix_latent_scale, bool),
            (config.validation, "interval", args.validation_interval, int),
            (config.validation.rule, "patience", args.patience, int),
            (config.validation.rule, "min_improvement", args.min_improvement, float)):
        if value is not None:
            setattr(holder, key, convert(value))
    options = {"config": repr(config)}
    if valid is not None:
        options["validation"] = f"{args.validation} ({valid.shape[0]} poses)"
    model, report = core.train_gpdm(Y, lengths, config, validation_poses=valid, on_iteration=on_iteration)
    X = np.asarray(model.X)
    rms = float(np.sqrt(np.mean((np.asarray(model.fitted) - Y) ** 2)))
    rms_per_dim_sd = float(np.sqrt(np.mean(((np.asarray(model.fitted) - Y) / (Y.std(0) + 1e-12)) ** 2)))
    held_rms = None
    if held.shape[0] > 0:
        t1 = time.time()
        recon = np.asarray(model.predict_mean(model.project_all(held, 100)))
        held_rms = float(np.sqrt(np.mean((recon - held) ** 2)))
        held_s = time.time() - t1
    log = report["log"]
    values = [entry["value"] for entry in log]
    # Standard criterion (libLBFGS "delta" test): the objective fell less than 1e-5 |f| over the last 10
    # iterations, i.e. below 1e-6 |f| per iteration on average. First iteration of the full-data stage where it held.
    first_converged = None
    for i in range(10, len(values)):
        if values[i - 10] - values[i] <= 1e-5 * max(abs(values[i]), abs(values[i - 10]), 1.0):
            first_converged = {"iteration": log[i]["iteration"], "seconds": round(log[i]["seconds"], 1),
                               "value": values[i]}
            break
    rate = None
    if len(values) > 10:
        rate = (values[-11] - values[-1]) / abs(values[-1]) / 10
    if args.log_json:
        with open(args.log_json, "w") as f:
            json.dump(log, f)
    out = {
        "frames": int(Y.shape[0]), "pose_dim": int(Y.shape[1]), "sequences": lengths, "fps": args.fps,
        "latent_dim": args.latent_dim, "dynamics_weight": args.dynamics_weight, "balanced": args.balanced,
        "inducing": args.inducing, "threads": args.threads,
        "modelled_dims": int(np.asarray(model.arrays()["gpdm.active_dims"]).size),
        "load_seconds": round(load_s, 2), "train_seconds": round(report["seconds"], 1),
        "iterations": report["iterations"], "evaluations": report["evaluations"],
        "seconds_per_evaluation": round(report["seconds"] / max(1, report["evaluations"]), 3),
        "stop_reason": report["stop_reason"], "converged": report["converged"],
        "seconds_per_iteration": round(log[-1]["seconds"] / max(1, len(log)), 3) if log else None,
        "criterion_1e-6_per_iteration_over_10": first_converged,
        "final_relative_decrease_per_iteration": rate,
        "final_gradient_norm": log[-1]["gradient_norm"] if log else None,
        "warm_start": {k: report[k] for k in ("warm_start_frames", "warm_start_iterations",
                                               "warm_start_evaluations", "warm_start_seconds")},
        "options": options,
        "validation": {"checks": [{k: (round(v, 5) if isinstance(v, float) else v) for k, v in c.items()}
                                  for c in report["validation"]],
                       "best_iteration": report["best_validation_iteration"],
                       "best_rms_rad": report["best_validation_rms"], "early_stopped": report["early_stopped"],
                       "seconds_in_checks": round(report["validation_seconds"], 1)} if valid is not None else None,
        "initial_value": report["initial_value"], "final_value": report["final_value"],
        "buffer_MiB": round(report["buffer_bytes"] / 2 ** 20, 1),
        "peak_rss_MiB": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "reconstruction_rms_rad": rms, "reconstruction_rms_over_sd": rms_per_dim_sd,
        "pose_sd_mean_rad": float(Y.std(0).mean()),
        "heldout_frames": int(held.shape[0]), "heldout_projection_rms_rad": held_rms,
        "heldout_seconds_per_projection": round(held_s / held.shape[0], 4) if held_rms is not None else None,
        "mapping_noise_sd_scaled": float(1 / np.sqrt(model.mapping.noise_precision)),
        "mapping_inverse_width": float(model.mapping.rbf_inverse_width),
        "latent_rms": float(np.sqrt(np.mean(X ** 2))),
        "scales_min_max": [float(np.min(model.scales)), float(np.max(model.scales))],
        "latent_steps": core.latent_path_statistics(X, lengths),
        "gesture_fraction": float(np.mean(labels)),
    }
    print(json.dumps(out, indent=1))
    if args.save:
        arrays = model.arrays()
        np.savez_compressed(args.save, labels=labels, **{k.replace(".", "__"): v for k, v in arrays.items()})
        print(f"saved {args.save}", file=sys.stderr)


if __name__ == "__main__":
    main()

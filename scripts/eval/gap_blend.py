#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""How much of the GP transition's shape to keep: the sweep behind synth::kTransitionShapeSpanSeconds.

On each take, the gap test's gaps (scripts/eval/gaps.py: GAPS_PER_LENGTH per length, a motion model trained on the
rest of the take, two real frames known on each side) are filled by the blend (1 - w) H + w P of the cubic Hermite H
of the known poses and the GP transition P decoded as capture decoding joins it without the blend (gaps.fill,
blend_fps 0), for w from 0 to 1 in steps of 0.05. For each length: the weight with the lowest mean position error
whose jerk is at least MIN_JERK of the real gap's (on the 0.1 grid the default was chosen on, and on the 0.05 grid);
then a line through 0, w = span / T, fitted (least squares) to the lengths whose weight is below 1 (a length where
no weight reaches MIN_JERK is left out), span = (gap frames + 1) / fps, the time between the known frames either
side. Positions on the gap model's own skeleton.

Usage: /usr/bin/python3 scripts/eval/gap_blend.py [--takes 001_Neutral_0,003_Neutral_2] [--fps 15]
Prints a Markdown table (position error cm / jerk ratio per weight, the chosen weights) and the fitted T per take
and grid. About 4 minutes on 2 cores.
ZEGGS data is CC BY-NC-ND: this script only reads it.
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import repo  # noqa: E402
from eval import gaps as G  # noqa: E402
from eval import metrics as M  # noqa: E402
from eval import training  # noqa: E402

WEIGHTS = np.round(np.arange(0, 1.0001, 0.05), 2)
GRIDS = {"0.1": WEIGHTS[::2], "0.05": WEIGHTS}  # the default was chosen on the 0.1 grid; the finer one as a check
SHOWN = (0.0, 0.2, 0.4, 0.7, 1.0)
MIN_JERK = 0.7


def sweep(cb, take_bvh, joints, fps, gpdm_config):
    """{gap seconds: (gap frames, lerp error, {w: (position error cm, jerk ratio)})} for one take."""
    motion = cb.resample(cb.read_bvh(take_bvh), fps)
    Y = np.asarray(cb.pose_vectors(motion, joints)[0])
    out = {}
    for s in G.GAP_SECONDS:
        length = max(1, int(round(s * fps)))
        starts = G.gap_starts(len(Y), length, G.GAPS_PER_LENGTH, length)  # the gap test's seeds (seed 0)
        model, rows = G.train_without_gaps(cb, motion, starts, length, gpdm_config)

        def positions(P):
            m = cb.motion_from_pose_vectors(model.skeleton, np.ascontiguousarray(P), joints, model.fps)
            names = m.joint_names
            return np.asarray(cb.world_positions(m))[:, [names.index(j) for j in G_JOINTS], :]

        X = np.asarray(model.latent)
        pos = {w: [] for w in WEIGHTS}
        jerk = {w: [] for w in WEIGHTS}
        lerp = []
        for k, a in enumerate(starts):
            after = rows[k + 1]
            ends = np.vstack([X[after - 2], X[after - 1], X[after], X[after + 1]])
            real = positions(Y[a - 2:a + length + 2])
            real_jerk = M.derivative_norms(real, fps, 3).mean()
            hermite = G.fill(cb, model, Y, a, length, "cubic Hermite", ends)
            gp = G.fill(cb, model, Y, a, length, "pipeline", ends, blend_fps=0.0)  # the GP transition unblended
            lp = positions(G.fill(cb, model, Y, a, length, "pose lerp", ends))
            lerp.append(np.linalg.norm(lp[2:-2] - real[2:-2], axis=-1).mean())
            for w in WEIGHTS:
                P = positions(hermite + w * (gp - hermite))
                pos[w].append(np.linalg.norm(P[2:-2] - real[2:-2], axis=-1).mean())
                jerk[w].append(M.derivative_norms(P, fps, 3).mean() / real_jerk)
        out[s] = (length, float(np.mean(lerp)), {w: (float(np.mean(pos[w])), float(np.mean(jerk[w]))) for w in WEIGHTS})
        print("  %s: %g s done" % (os.path.basename(take_bvh), s), file=sys.stderr, flush=True)
    return out


G_JOINTS = ["RightHand", "LeftHand", "RightForeArm", "LeftForeArm"]  # wrists and elbows, as scripts/evaluate.py


def chosen(res, grid):
    """Per length, the lowest-error weight of `grid` with jerk >= MIN_JERK, or None where no weight reaches it."""
    out = {}
    for s, (_length, _lerp, cells) in res.items():
        ok = [w for w in grid if cells[w][1] >= MIN_JERK]
        out[s] = min(ok, key=lambda w: cells[w][0]) if ok else None
    return out


def fitted_span(res, fps, grid):
    """T of w = span / T fitted (least squares, through 0) to the lengths with a chosen weight below 1."""
    pick = chosen(res, grid)
    used = [s for s in res if pick[s] is not None and pick[s] < 1]
    spans = np.array([(res[s][0] + 1) / fps for s in used])
    w = np.array([pick[s] for s in used])
    return float(np.sum(spans * spans) / np.sum(spans * w)) if np.sum(spans * w) > 0 else float("nan")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--takes", default="001_Neutral_0,003_Neutral_2")
    ap.add_argument("--fps", type=float, default=15.0)
    training.add_arguments(ap)
    args = ap.parse_args(argv)
    zeggs = repo.shared_data("zeggs")
    takes = args.takes.split(",")
    missing = [t for t in takes if not os.path.isfile(os.path.join(zeggs, t + ".bvh"))]
    if missing:
        print("gap_blend: skipped, shared data not found: %s" % ", ".join(missing), file=sys.stderr)
        return 0
    cb = repo.load_native()
    joints = list(cb.load_model(repo.DEMO_MODEL).pose_joints)
    config = training.gpdm_config(cb, args.inducing, args.iterations)
    print("| take | gap | " + " | ".join("w = %g" % w for w in SHOWN) + " | pose lerp | "
          + " | ".join("chosen w (%s grid)" % g for g in GRIDS) + " |")
    print("|---|---|" + "---|" * (len(SHOWN) + 1 + len(GRIDS)))
    spans = {}
    for take in takes:
        res = sweep(cb, os.path.join(zeggs, take + ".bvh"), joints, args.fps, config)
        picks = {g: chosen(res, grid) for g, grid in GRIDS.items()}
        for s, (_length, lerp, cells) in res.items():
            print("| %s | %g s | " % (take[:3], s) + " | ".join("%.2f / %.2fx" % cells[w] for w in SHOWN)
                  + " | %.2f | " % lerp
                  + " | ".join("none" if p[s] is None else "%g" % p[s] for p in picks.values()) + " |")
        spans[take] = {g: fitted_span(res, args.fps, grid) for g, grid in GRIDS.items()}
    for take, fits in spans.items():
        print("%s: full weight at " % take + ", ".join("%.2f s (%s grid)" % (t, g) for g, t in fits.items()))
    for g in GRIDS:
        print("mean of the takes' fits (%s grid): %.2f s" % (g, np.mean([f[g] for f in spans.values()])))
    return 0


if __name__ == "__main__":
    sys.exit(main())

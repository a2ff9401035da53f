#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Picture of one generation: waveform, the CRF's gesture probability and labels, and the generated wrists.

usage: plot_generated.py MODEL SPEECH OUT.png [--fps 30] [--seed 0] [--bvh OUT.bvh]
Runs the same pipeline as `coverbal generate` through the Python module and plots what came out; with
--bvh it also writes the motion.
"""
import argparse
import os

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import repo  # noqa: E402

_coverbal = repo.load_native()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("speech")
    ap.add_argument("out")
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--bvh")
    args = ap.parse_args()

    model = _coverbal.load_model(args.model)
    g = _coverbal.generate(model, args.speech, fps=args.fps, seed=args.seed)
    feats = _coverbal.compute_features(args.speech, fps=model.fps)
    if args.bvh:
        _coverbal.write_bvh(args.bvh, g["motion"])
    motion = g["motion"]
    ann = _coverbal.annotate(motion)
    t_out = np.arange(motion.frames) / args.fps
    t_lab = np.arange(len(g["labels"])) / model.fps

    fig, axes = plt.subplots(3, 1, figsize=(12, 6.5), sharex=True, gridspec_kw={"height_ratios": [1.2, 1, 2]})
    ax = axes[0]
    energy = np.where(feats["speaking"], feats["values"][:, 1], np.nan)
    ax.plot(t_lab, energy, color="tab:gray", lw=1)
    ax.fill_between(t_lab, 0, 1, where=feats["speaking"], transform=ax.get_xaxis_transform(), color="tab:green",
                    alpha=0.15, step="post", label="speech activity")
    ax.set_ylabel("energy\n(log RMS)")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(f"{os.path.basename(args.speech)} -> gestures ({os.path.basename(args.model)}, seed {args.seed})")
    ax = axes[1]
    if g["marginals"].size:
        ax.plot(t_lab, g["marginals"][:, 1], color="tab:blue", lw=1, label="CRF p(gesture)")
    ax.fill_between(t_lab, 0, g["labels"], step="post", color="tab:orange", alpha=0.5, label="label track (Viterbi)")
    ax.set_ylim(-0.05, 1.05)
    ax.set_ylabel("gesture")
    ax.legend(loc="upper right", fontsize=8)
    ax = axes[2]
    ax.plot(t_out, ann["lift"][:, 0], label=f"left wrist ({ann['left_wrist']})", lw=1)
    ax.plot(t_out, ann["lift"][:, 1], label=f"right wrist ({ann['right_wrist']})", lw=1)
    ax.axhline(0.25, color="k", ls="--", lw=0.8, label="annotation threshold")
    ax.set_ylabel("generated wrist lift\n(arm lengths)")
    ax.set_xlabel("time (s)")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}" + (f" and {args.bvh}" if args.bvh else ""))


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Plots a take's automatic gesture annotation: wrist lift per arm, the threshold, and the label track.

usage: plot_annotation.py TAKE.bvh OUT.png [--fps 15] [--threshold 0.25]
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
    ap.add_argument("take")
    ap.add_argument("out")
    ap.add_argument("--fps", type=float, default=15.0)
    ap.add_argument("--threshold", type=float, default=0.25)
    args = ap.parse_args()

    ann = _coverbal.annotate_bvh(args.take, fps=args.fps, threshold=args.threshold)
    labels = np.asarray(ann["labels"])
    lift = np.asarray(ann["lift"])
    t = np.arange(len(labels)) / args.fps
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(12, 4.5), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    ax1.plot(t, lift[:, 0], label=f"left wrist ({ann['left_wrist']})", lw=0.9)
    ax1.plot(t, lift[:, 1], label=f"right wrist ({ann['right_wrist']})", lw=0.9)
    ax1.axhline(args.threshold, color="k", ls="--", lw=0.8, label=f"threshold {args.threshold:g}")
    ax1.set_ylabel("wrist lift\n(arm lengths above hanging)")
    ax1.legend(loc="upper right", fontsize=8)
    ax1.set_title(f"{os.path.basename(args.take)}: automatic gesture annotation at {args.fps:g} fps "
                  f"({sum(1 for s in ann['segments'] if s[0] == 1)} gesture / "
                  f"{sum(1 for s in ann['segments'] if s[0] == 0)} non-gesture segments)")
    ax2.fill_between(t, 0, labels, step="post", color="tab:orange", alpha=0.8)
    ax2.set_yticks([0, 1])
    ax2.set_yticklabels(["rest", "gesture"])
    ax2.set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

# SPDX-License-Identifier: GPL-3.0-or-later
"""The picture of `coverbal manifold --plot`: a model's GPDM latent space like the paper's Figure 3. The coverbal
tool carries this file (embedded when it is built) and runs it with python3:

  python3 scripts/plots/manifold.py POINTS.csv ARROWS.csv OUT.png TITLE "name0|name1|..."

POINTS.csv (pc1, pc2, label, take) is `coverbal manifold --csv` output; ARROWS.csv (x, y, dx, dy) the dynamics
field on a grid.
"""
import sys

import numpy as np

COLORS = ["tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange"]


def draw(points_csv, arrows_csv, out, title, label_names):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    pts = np.loadtxt(points_csv, delimiter=",", skiprows=1, ndmin=2)
    arr = np.loadtxt(arrows_csv, delimiter=",", skiprows=1, ndmin=2)
    x, y, label, seq = pts[:, 0], pts[:, 1], pts[:, 2].astype(int), pts[:, 3].astype(int)
    fig, ax = plt.subplots(figsize=(8, 7))
    for s in np.unique(seq):
        m = seq == s
        ax.plot(x[m], y[m], "-", color="0.7", lw=0.4, zorder=1)
    for k, name in enumerate(label_names.split("|")):
        m = label == k
        ax.scatter(x[m], y[m], s=5, c=COLORS[k % len(COLORS)], label=name, zorder=2)
    ax.quiver(arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3], color="k", alpha=0.6, angles="xy", zorder=3, width=0.003)
    ax.legend(loc="upper right")
    ax.set_xlabel("latent PC 1")
    ax.set_ylabel("latent PC 2")
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=120)


if __name__ == "__main__":
    draw(*sys.argv[1:6])

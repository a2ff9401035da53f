# SPDX-License-Identifier: GPL-3.0-or-later
"""The picture of `coverbal features --plot`: waveform, f0, energy, NAQ, tenseness and speech activity on one
time axis. The coverbal tool carries this file (embedded when it is built) and runs it with python3:

  python3 scripts/plots/features.py FEATURES.csv ENVELOPE.txt OUT.png TITLE

FEATURES.csv is `coverbal features -o` output; ENVELOPE.txt holds lines "time min max" of the waveform.
"""
import sys

import numpy as np


def draw(csv, env, out, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    with open(csv) as fh:
        names = fh.readline().strip().split(",")
    data = np.loadtxt(csv, delimiter=",", skiprows=1, comments="#", ndmin=2)
    col = {n: i for i, n in enumerate(names)}
    t = data[:, col["time_s"]]
    e = np.loadtxt(env, ndmin=2)
    fig, ax = plt.subplots(6, 1, sharex=True, figsize=(14, 11))
    ax[0].fill_between(e[:, 0], e[:, 1], e[:, 2], color="0.3", linewidth=0)
    ax[0].set_ylabel("waveform")
    sp = data[:, col["speaking"]] > 0
    f0 = np.where(data[:, col["f0_hz"]] > 0, data[:, col["f0_hz"]], np.nan)
    tr = np.where(data[:, col["tracker_f0_hz"]] > 0, data[:, col["tracker_f0_hz"]], np.nan)
    ax[1].plot(t, tr, ".", color="0.75", markersize=2, label="tracker (ungated)")
    ax[1].plot(t, f0, ".", color="C0", markersize=3, label="f0 (speaking)")
    ax[1].set_ylabel("f0 [Hz]")
    ax[1].legend(loc="upper right", fontsize=7)
    ax[2].plot(t, np.where(sp, data[:, col["energy_db"]], np.nan), color="C1")
    ax[2].set_ylabel("energy [dB]")
    naq = np.where(data[:, col["naq"]] > 0, data[:, col["naq"]], np.nan)
    ax[3].plot(t, naq, ".", color="C2", markersize=3)
    ax[3].set_ylabel("NAQ")
    for name, c in (("tense_low", "C0"), ("tense_mid", "C7"), ("tense_high", "C3")):
        ax[4].plot(t, np.where(sp, data[:, col[name]], np.nan), color=c, label=name.replace("tense_", ""))
    ax[4].set_ylabel("tenseness p")
    ax[4].set_ylim(-0.05, 1.05)
    ax[4].legend(loc="upper right", fontsize=7)
    ax[5].fill_between(t, 0, sp.astype(float), step="mid", color="C4", alpha=0.6, label="speaking")
    ax[5].step(t, data[:, col["voiced"]] * 0.5, where="mid", color="k", linewidth=0.8, label="voiced")
    ax[5].set_ylabel("activity")
    ax[5].set_yticks([])
    ax[5].legend(loc="upper right", fontsize=7)
    ax[5].set_xlabel("time [s]")
    ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    draw(*sys.argv[1:5])

#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Validation report for the speech features (docs/features.md).

f0 and voicing are compared frame by frame (10 ms) with Praat's autocorrelation pitch tracker
(`praat --run`, To Pitch (ac) with the same 60-500 Hz range) on real speech:
  gross pitch error (GPE): fraction of frames both call voiced where our f0 is more than 20 % off Praat's;
  voicing agreement: fraction of frames with the same voiced/unvoiced decision.
Targets (issue 3): GPE < 5 %, voicing agreement > 90 %. Exit status 1 if a target is missed.

usage: python3 scripts/validate_features.py [--build BUILD_DIR] [--shared DATA_DIR] [files...]
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import repo

PRAAT_SCRIPT = r"""
form Pitch track
  sentence infile
  sentence outfile
  real floor 60
  real ceiling 500
endform
s = Read from file: infile$
n = Get number of channels
if n > 1
  m = Convert to mono
endif
p = To Pitch: 0.01, floor, ceiling
nf = Get number of frames
t1 = Get time from frame number: 1
writeFileLine: outfile$, "t1 ", fixed$(t1, 6), " frames ", nf
for i to nf
  f = Get value in frame: i, "Hertz"
  if f = undefined
    f = 0
  endif
  appendFileLine: outfile$, fixed$(f, 3)
endfor
"""


def praat_pitch(path, floor=60.0, ceiling=500.0):
    """Praat's f0 per frame: (times [n], f0 [n] with 0 for unvoiced)."""
    with tempfile.TemporaryDirectory() as tmp:
        script = os.path.join(tmp, "pitch.praat")
        out = os.path.join(tmp, "pitch.txt")
        with open(script, "w") as f:
            f.write(PRAAT_SCRIPT)
        subprocess.run(["praat", "--run", script, os.path.abspath(path), out, str(floor), str(ceiling)],
                       check=True, capture_output=True)
        with open(out) as f:
            header = f.readline().split()
            f0 = np.array([float(line) for line in f if line.strip()])
    t1 = float(header[1])
    return t1 + 0.01 * np.arange(len(f0)), f0


def compare(ours_t, ours_f0, praat_t, praat_f0):
    """Frame-by-frame comparison at Praat's frame times (nearest of our 10 ms frames)."""
    idx = np.clip(np.rint(praat_t / 0.01).astype(int), 0, len(ours_f0) - 1)
    ok = np.abs(ours_t[idx] - praat_t) <= 0.0051
    a, b = ours_f0[idx][ok], praat_f0[ok]
    va, vb = a > 0, b > 0
    both = va & vb
    gpe = float(np.mean(np.abs(a[both] / b[both] - 1) > 0.2)) if both.any() else float("nan")
    fine = np.abs(a[both] / b[both] - 1) <= 0.2
    return {
        "frames": int(ok.sum()),
        "both_voiced": int(both.sum()),
        "voicing_agreement": float(np.mean(va == vb)),
        "gpe": gpe,
        "ours_voiced_praat_not": float(np.mean(va & ~vb)),
        "praat_voiced_ours_not": float(np.mean(~va & vb)),
        "fine_error_cents": float(np.median(np.abs(1200 * np.log2(a[both][fine] / b[both][fine])))) if fine.any() else float("nan"),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", help="CMake build folder holding native/_coverbal*.so (default: see scripts/repo.py)")
    ap.add_argument("--shared", default=repo.shared_data())
    ap.add_argument("files", nargs="*")
    args = ap.parse_args()
    _coverbal = repo.load_native(args.build)

    files = args.files or [os.path.join(args.shared, p) for p in
                           ("speech/jfk.flac", "zeggs/001_Neutral_0.wav", "zeggs/003_Neutral_2.wav")]
    files = [f for f in files if os.path.exists(f)]
    if not files:
        print("no input files found (shared data absent?)")
        return 0
    failed = False
    print(f"{'file':28s} {'frames':>7s} {'both V':>7s} {'GPE %':>7s} {'V agree %':>9s} "
          f"{'V/u %':>6s} {'u/V %':>6s} {'fine c':>7s} {'x RT':>7s}")
    for path in files:
        t0 = time.perf_counter()
        d = _coverbal.compute_features(path, fps=100.0)  # rows at k/100 s = our analysis frames
        elapsed = time.perf_counter() - t0
        ours_f0 = np.asarray(d["f0"])
        ours_t = np.arange(len(ours_f0)) * 0.01
        pt, pf = praat_pitch(path)
        r = compare(ours_t, ours_f0, pt, pf)
        rtf = d["duration_s"] / elapsed
        print(f"{os.path.basename(path):28s} {r['frames']:7d} {r['both_voiced']:7d} {100 * r['gpe']:7.2f} "
              f"{100 * r['voicing_agreement']:9.2f} {100 * r['ours_voiced_praat_not']:6.2f} "
              f"{100 * r['praat_voiced_ours_not']:6.2f} {r['fine_error_cents']:7.1f} {rtf:7.0f}")
        if not (r["gpe"] < 0.05 and r["voicing_agreement"] > 0.90):
            failed = True
    print("GPE: both voiced, >20 % off Praat. V/u: we say voiced, Praat not; u/V: the reverse. "
          "fine c: median |error| in cents of the frames within 20 %. x RT: whole feature extraction "
          "(incl. Python call) speed in multiples of real time.")
    print("targets: GPE < 5 %, voicing agreement > 90 %:", "MISSED" if failed else "met")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

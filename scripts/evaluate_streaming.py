#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""How far the speech model's labels move when speech is labelled as a stream, for the bundled demo model on real
speech, against the offline labels (whole-recording features and Viterbi path):

1. streaming_crf.md: only the decoder streamed, fixed-lag Viterbi (native/crf/fixed_lag.h) on the features of the
   whole file. A lag of L frames at the model's rate adds L / fps seconds of latency, on top of the observation
   window's context frames (docs/crf.md) that any decoder waits for.
2. streaming_chain.md: the whole chain streamed (coverbal.stream_speech_labels, native/model/stream_labels.h):
   causal features (pitch lag, activity lag, pause hold; running levels and calibration), causal CRF inputs
   (running medians) and the fixed-lag decoder, for each setting of CHAIN, with its algorithmic latency.

For each speech file (the ZEGGS takes with audio and jfk.flac): agreement with the offline labels (share of
frames), the gesture share of both, and the number of label runs of both. Nothing is tuned on these figures;
the pause hold of the features was chosen on the ZEGGS training takes' speech-activity agreement
(docs/features.md "Streaming").

Usage: python3 scripts/evaluate_streaming.py [--out out/streaming] [--lags 0,1,2,4,8,16] [--chain all|none]
Module and data: as scripts/repo.py finds them.
"""
import argparse
import json
import os
import sys

import numpy as np

import repo  # noqa: E402  (scripts/repo.py: this checkout's paths and the _coverbal loader)


# (pitch lag, activity lag: 10 ms analysis frames; pause hold: s; CRF lag, observation rows waited for (-1: the
# window's whole reach): motion frames) of the chain measured.
CHAIN = [(2, 5, 0.3, 1, 0), (2, 5, 0.3, 1, 1), (2, 5, 0.3, 1, -1), (5, 15, 0.3, 2, 0), (5, 15, 0.3, 2, -1),
         (5, 25, 0.3, 2, -1), (5, 40, 0.3, 4, -1)]


# The columns both tables end with: (heading, format, key or keys of a row).
COMMON_COLUMNS = [("agreement", "%.4f", "agreement"),
                  ("gesture share offline / stream", "%.3f / %.3f", ("share_offline", "share_stream")),
                  ("label runs offline / stream", "%d / %d", ("runs_offline", "runs_stream"))]


def write_table(out, stem, rows, columns):
    """OUT/STEM.md (a Markdown table of `columns`) and OUT/STEM.json (the rows); prints the table."""
    lines = ["| " + " | ".join(c[0] for c in columns) + " |", "|" + "---|" * len(columns)]
    for r in rows:
        cells = [fmt % tuple(r[k] for k in (key if isinstance(key, tuple) else (key,))) for _, fmt, key in columns]
        lines.append("| " + " | ".join(cells) + " |")
    table = "\n".join(lines) + "\n"
    with open(os.path.join(out, stem + ".md"), "w") as fh:
        fh.write(table)
    with open(os.path.join(out, stem + ".json"), "w") as fh:
        json.dump(rows, fh, indent=1)
    print(table)


def runs(labels):
    labels = np.asarray(labels)
    return int(1 + np.count_nonzero(labels[1:] != labels[:-1])) if len(labels) else 0


def speech_files():
    out = []
    zeggs = repo.shared_data("zeggs")
    if os.path.isdir(zeggs):
        out += [os.path.join(zeggs, f) for f in sorted(os.listdir(zeggs)) if f.endswith(".wav")]
    jfk = repo.shared_data("speech", "jfk.flac")
    out.append(jfk if os.path.isfile(jfk) else os.path.join(repo.ASSETS, "speech", "jfk.flac"))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=os.path.join(repo.ROOT, "out", "streaming"))
    ap.add_argument("--lags", default="0,1,2,4,8,16")
    ap.add_argument("--model", default=repo.DEMO_MODEL)
    ap.add_argument("--chain", choices=("all", "none"), default="all", help="measure the streamed chain too")
    args = ap.parse_args(argv)
    cb = repo.load_native()
    model = cb.load_model(args.model)
    lags = [int(x) for x in args.lags.split(",")]
    rows, chain = [], []
    for path in speech_files():  # jfk.flac at least: the bundled copy where no shared data is
        offline = np.asarray(cb.speech_labels(model, path))
        for lag in lags:
            stream = np.asarray(cb.speech_labels(model, path, lag=lag))
            rows.append(dict(speech=os.path.basename(path), frames=len(offline), lag=lag,
                             latency_s=lag / model.fps, agreement=float(np.mean(stream == offline)),
                             share_offline=float(np.mean(offline > 0)), share_stream=float(np.mean(stream > 0)),
                             runs_offline=runs(offline), runs_stream=runs(stream)))
        for pitch_lag, activity_lag, hold, crf_lag, ahead in (CHAIN if args.chain == "all" else []):
            got = cb.stream_speech_labels(model, path, pitch_lag=pitch_lag, activity_lag=activity_lag,
                                          gap_hold_s=hold, crf_lag=crf_lag, observation_ahead=ahead)
            stream = np.asarray(got["labels"])
            chain.append(dict(speech=os.path.basename(path), frames=len(offline), pitch_lag=pitch_lag,
                              activity_lag=activity_lag, gap_hold_s=hold, crf_lag=crf_lag, observation_ahead=ahead,
                              latency_s=got["latency_s"], agreement=float(np.mean(stream == offline)),
                              share_offline=float(np.mean(offline > 0)), share_stream=float(np.mean(stream > 0)),
                              runs_offline=runs(offline), runs_stream=runs(stream),
                              observation_shown="all" if ahead < 0 else str(ahead)))
    os.makedirs(args.out, exist_ok=True)
    write_table(args.out, "streaming_crf", rows, [
        ("speech", "%s", "speech"), ("frames", "%d", "frames"), ("lag (frames)", "%d", "lag"),
        ("lag (s)", "%.3f", "latency_s")] + COMMON_COLUMNS)
    if chain:
        write_table(args.out, "streaming_chain", chain, [
            ("speech", "%s", "speech"), ("pitch / activity lag (10 ms)", "%d / %d", ("pitch_lag", "activity_lag")),
            ("pause hold (s)", "%.2f", "gap_hold_s"), ("CRF lag (frames)", "%d", "crf_lag"),
            ("observation rows waited for", "%s", "observation_shown"),
            ("latency (s)", "%.3f", "latency_s")] + COMMON_COLUMNS)
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""How far the speech model's labels move when speech is labelled as a stream, for the bundled demo model on real
speech, against the offline labels (whole-recording features and Viterbi path):

1. streaming_crf.md: only the decoder streamed, fixed-lag Viterbi (native/crf/fixed_lag.h) on the features of the
   whole file. A lag of L frames at the model's rate adds L / fps seconds of latency, on top of the observation
   window's context frames (docs/crf.md) that any decoder waits for.
2. streaming_chain.md: the whole chain streamed (coverbal.stream_speech_labels, native/model/stream_labels.h):
   causal features (pitch lag, activity lag, pause hold; running levels and calibration), causal CRF inputs
   (running medians) and the fixed-lag decoder with its switch penalty, for each setting of CHAIN, with its algorithmic
   latency and the agreement of its speaking flags with offline speech activity (generate()'s).
3. streaming_motion.md: the live session (coverbal.StreamSession, native/stream/session.h), speech pushed 10 ms
   at a time, poses at 30 fps, against generate() on the same file: the smoothness measures of scripts/evaluate.py
   (jerk, acceleration, wrist speed, 4-15 Hz wrist power over the wrists and elbows, eval/metrics.py, glitch-free
   frames) as ratios to the mean of generate() over five variation seeds, the stream's mean over the same seeds,
   each with its band (least and most over the seeds), the real take of the speech where there is one, the gesture share and label runs per minute, and the
   latency the poses left with (the most a pose left after its time), for each preset.
4. streaming_motion_held_out.md (--held-out): the same on speech the motion model never saw. The demo model's takes
   are its own training takes, and offline on a training take's speech fits that take's own segments to its runs
   (their lengths match), replaying much of the capture; so one model per ZEGGS take with audio is trained here (the
   settings of scripts/evaluate.py; kept in OUT as model_<take>_M<inducing>_i<iterations>.cvb and reused) and measured on every other speech
   file.

For each speech file (the ZEGGS takes with audio and jfk.flac): agreement with the offline labels (share of
frames), the gesture share of both, and the number of label runs of both. The pause hold of the features was chosen
on the ZEGGS training takes' speech-activity agreement (docs/features.md "Streaming"), the default preset's switch
penalty on the same takes' label runs (docs/streaming.md); jfk.flac is the speech nothing was chosen on.

Usage: python3 scripts/evaluate_streaming.py [--out out/streaming] [--lags 0,1,2,4,8,16] [--chain all|none]
                                            [--motion all|none] [--held-out]
Module and data: as scripts/repo.py finds them.
"""
import argparse
import json
import os
import sys

import numpy as np

import repo  # noqa: E402  (scripts/repo.py: this checkout's paths and the _coverbal loader)
from eval.audio import read_audio_mono  # noqa: E402
from eval.metrics import smoothness  # noqa: E402
from eval import training  # noqa: E402


# (pitch lag, activity lag: 10 ms analysis frames; pause hold: s; CRF lag, observation rows waited for (-1: the
# window's whole reach): motion frames; switch penalty: nats per change of label in the decoder) of the chain
# measured. The "low" preset is the first row, "default" the fifth.
CHAIN = [(1, 7, 0.325, 1, 0, 0.25), (1, 7, 0.325, 1, 0, 1.0), (1, 7, 0.325, 1, 1, 0.25), (1, 7, 0.325, 1, -1, 0.25),
         (5, 12, 0.3, 2, 0, 1.2), (5, 12, 0.3, 2, 0, 0.0), (5, 15, 0.3, 2, 0, 1.0), (5, 15, 0.3, 2, -1, 1.0),
         (5, 25, 0.3, 2, -1, 1.0), (5, 40, 0.3, 4, -1, 1.0),
         (5, 12, 0.3, 2, 0, 1.0),  # the default preset before its penalty was chosen on a finer grid
         (5, 12, 0.0, 2, 0, 1.2),  # the default preset with no pause held
         (2, 5, 0.3, 1, 0, 0.0),  # the low preset before its lags, hold and penalty were chosen on a grid
         (5, 70, 0.0, 2, 0, 1.2)]  # the last: an activity lag of the gap fill's 0.7 s, so every pause's end is known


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


MOTION_FPS = 30
MOTION_JOINTS = ["RightHand", "LeftHand", "RightForeArm", "LeftForeArm"]  # wrists first (scripts/evaluate.py)
SMOOTHNESS = ("jerk", "acceleration", "wrist_speed", "band_power")


def positions(cb, motion):
    names = motion.joint_names
    return np.asarray(cb.world_positions(motion))[:, [names.index(j) for j in MOTION_JOINTS], :]


def streamed(cb, model, samples, rate, preset, seed=0):
    """The session's poses for samples pushed 10 ms at a time: (motion, model-rate labels, latency_s, latest, counts)."""
    session = cb.StreamSession(model, preset=preset, fps=MOTION_FPS, seed=seed)
    chunk = max(1, int(round(rate / 100)))
    parts = [session.push(samples[i:i + chunk], rate) for i in range(0, len(samples), chunk)] + [session.flush()]
    joined = {k: np.concatenate([p[k] for p in parts]) for k in ("poses", "frames", "labels", "decided_s")}
    latest = float(np.max(joined["decided_s"] - joined["frames"] / MOTION_FPS))
    return (cb.motion_from_poses(model, joined["poses"], float(MOTION_FPS)), joined["labels"], session.latency_s,
            latest, session.counts)


OFFLINE_SEEDS = (0, 1, 2, 3, 4)  # the offline band: generate() with these variation seeds


def real_take(cb, model, path):
    """The capture of this speech (a ZEGGS take's BVH beside its WAV) in the model's canonical frame, or None."""
    bvh = os.path.splitext(path)[0] + ".bvh"
    if not os.path.isfile(bvh):
        return None
    from evaluate import canonical  # noqa: E402  (scripts/evaluate.py: every system measured in one frame)
    raw = cb.resample(cb.read_bvh(bvh), float(MOTION_FPS))
    return canonical(cb, raw, model.skeleton, list(model.pose_joints), float(MOTION_FPS))[0]


def motion_rows(cb, model, path, presets):
    """The real take (where there is one), offline generate() over OFFLINE_SEEDS (its mean, and the band: the least
    and most of each measure over the seeds), and the live session over the same seeds (its mean and band), measured alike; ratios to the offline mean."""
    name = os.path.basename(path)
    samples, rate = read_audio_mono(path)
    samples = samples.astype(np.float32)
    minutes = len(samples) / rate / 60
    offline = []
    for seed in OFFLINE_SEEDS:
        g = cb.generate(model, path, fps=float(MOTION_FPS), seed=seed)
        offline.append(smoothness(positions(cb, g["motion"]), MOTION_FPS))
    labels = np.asarray(g["labels"])
    mean = {k: float(np.mean([o[k] for o in offline])) for k in SMOOTHNESS}

    def row(system, m, **extra):
        r = dict(speech=name, system=system, latency_s=float("nan"), latest_s=float("nan"), **extra)
        r.update({k: m[k] for k in SMOOTHNESS})
        r.update({k + "_ratio": m[k] / mean[k] for k in SMOOTHNESS})
        r.update({k + "_band": "%.2f-%.2f" % (min(o[k] for o in offline) / mean[k], max(o[k] for o in offline) / mean[k])
                  for k in SMOOTHNESS})
        return r

    rows = []
    real = real_take(cb, model, path)
    if real is not None:
        rows.append(row("real take", smoothness(positions(cb, real), MOTION_FPS), share=float("nan"),
                        runs_per_min=float("nan")))
    rows.append(row("offline (%d seeds)" % len(OFFLINE_SEEDS), mean, share=float(np.mean(labels > 0)),
                    runs_per_min=runs(labels) / minutes))
    for preset in presets:
        measured = []
        for seed in OFFLINE_SEEDS:
            motion, out_labels, latency, latest, counts = streamed(cb, model, samples, rate, preset, seed)
            measured.append(smoothness(positions(cb, motion), MOTION_FPS))
        # The output's labels, one per 30 fps frame, back at the model rate: every other frame (the same every seed).
        model_labels = out_labels[::int(round(MOTION_FPS / model.fps))]
        m = {k: float(np.mean([o[k] for o in measured])) for k in SMOOTHNESS}
        r = row("stream %s (%d seeds)" % (preset, len(OFFLINE_SEEDS)), m, share=float(np.mean(model_labels > 0)),
                runs_per_min=runs(model_labels) / minutes)
        r.update(latency_s=latency, latest_s=latest)
        r.update({k + "_band": "%.2f-%.2f" % (min(o[k] for o in measured) / mean[k], max(o[k] for o in measured) / mean[k])
                  for k in SMOOTHNESS})
        rows.append(r)
    return rows


def speech_files():
    out = []
    zeggs = repo.shared_data("zeggs")
    if os.path.isdir(zeggs):
        out += [os.path.join(zeggs, f) for f in sorted(os.listdir(zeggs)) if f.endswith(".wav")]
    jfk = repo.shared_data("speech", "jfk.flac")
    out.append(jfk if os.path.isfile(jfk) else os.path.join(repo.ASSETS, "speech", "jfk.flac"))
    return out


MODEL_COLUMN = [("motion model", "%s", "model")]


def held_out_motion(cb, out):
    """motion_rows of a model trained on each ZEGGS take with audio, on every speech file but that take's."""
    zeggs = repo.shared_data("zeggs")
    takes = [f[:-4] for f in sorted(os.listdir(zeggs)) if f.endswith(".wav")] if os.path.isdir(zeggs) else []
    if not takes:
        print("evaluate_streaming: --held-out skipped: no ZEGGS takes in %s" % zeggs, file=sys.stderr)
        return []
    os.makedirs(out, exist_ok=True)
    rows = []
    for take in takes:
        # The settings in the name: a model trained with other settings is never reused.
        path = os.path.join(out, "model_%s_M%d_i%d.cvb" % (take, training.GPDM_INDUCING, training.GPDM_ITERATIONS))
        if not os.path.exists(path):
            print("evaluate_streaming: training on %s" % take, file=sys.stderr, flush=True)
            model = cb.train_model([(os.path.join(zeggs, take + ".bvh"), os.path.join(zeggs, take + ".wav"))],
                                   gpdm=training.gpdm_config(cb))
            model.save(path)
        model = cb.load_model(path)
        for speech in speech_files():
            if os.path.basename(speech) != take + ".wav":
                rows += [dict(r, model=take[:3]) for r in motion_rows(cb, model, speech, cb.STREAM_PRESETS)]
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=os.path.join(repo.ROOT, "out", "streaming"))
    ap.add_argument("--lags", default="0,1,2,4,8,16")
    ap.add_argument("--model", default=repo.DEMO_MODEL)
    ap.add_argument("--chain", choices=("all", "none"), default="all", help="measure the streamed chain too")
    ap.add_argument("--motion", choices=("all", "none"), default="all",
                    help="measure the live session's motion against generate() too")
    ap.add_argument("--held-out", action="store_true",
                    help="also train a model per ZEGGS take and measure the stream's motion on the other speech")
    args = ap.parse_args(argv)
    cb = repo.load_native()
    model = cb.load_model(args.model)
    lags = [int(x) for x in args.lags.split(",")]
    rows, chain, motion = [], [], []
    for path in speech_files():  # jfk.flac at least: the bundled copy where no shared data is
        offline = np.asarray(cb.speech_labels(model, path))
        speaking = np.asarray(cb.generate(model, path, seed=0)["speaking"]) if args.chain == "all" else None
        for lag in lags:
            stream = np.asarray(cb.speech_labels(model, path, lag=lag))
            rows.append(dict(speech=os.path.basename(path), frames=len(offline), lag=lag,
                             latency_s=lag / model.fps, agreement=float(np.mean(stream == offline)),
                             share_offline=float(np.mean(offline > 0)), share_stream=float(np.mean(stream > 0)),
                             runs_offline=runs(offline), runs_stream=runs(stream)))
        for pitch_lag, activity_lag, hold, crf_lag, ahead, penalty in (CHAIN if args.chain == "all" else []):
            got = cb.stream_speech_labels(model, path, pitch_lag=pitch_lag, activity_lag=activity_lag,
                                          gap_hold_s=hold, crf_lag=crf_lag, observation_ahead=ahead,
                                          switch_penalty=penalty)
            stream = np.asarray(got["labels"])
            chain.append(dict(speech=os.path.basename(path), frames=len(offline), pitch_lag=pitch_lag,
                              activity_lag=activity_lag, gap_hold_s=hold, crf_lag=crf_lag, observation_ahead=ahead,
                              switch_penalty=penalty,
                              latency_s=got["latency_s"], agreement=float(np.mean(stream == offline)),
                              speaking_agreement=float(np.mean(np.asarray(got["speaking"]) == speaking)),
                              share_offline=float(np.mean(offline > 0)), share_stream=float(np.mean(stream > 0)),
                              runs_offline=runs(offline), runs_stream=runs(stream),
                              observation_shown="all" if ahead < 0 else str(ahead)))
        if args.motion == "all":
            motion += motion_rows(cb, model, path, cb.STREAM_PRESETS)
    os.makedirs(args.out, exist_ok=True)
    write_table(args.out, "streaming_crf", rows, [
        ("speech", "%s", "speech"), ("frames", "%d", "frames"), ("lag (frames)", "%d", "lag"),
        ("lag (s)", "%.3f", "latency_s")] + COMMON_COLUMNS)
    if chain:
        write_table(args.out, "streaming_chain", chain, [
            ("speech", "%s", "speech"), ("pitch / activity lag (10 ms)", "%d / %d", ("pitch_lag", "activity_lag")),
            ("pause hold (s)", "%.3f", "gap_hold_s"), ("CRF lag (frames)", "%d", "crf_lag"),
            ("observation rows waited for", "%s", "observation_shown"), ("switch penalty", "%.2f", "switch_penalty"),
            ("latency (s)", "%.3f", "latency_s")] + COMMON_COLUMNS
            + [("speaking agreement", "%.4f", "speaking_agreement")])
    held_out = held_out_motion(cb, args.out) if args.held_out else []
    for stem, table in (("streaming_motion", motion), ("streaming_motion_held_out", held_out)):
        if not table:
            continue
        write_table(args.out, stem, table, (MODEL_COLUMN if table is held_out else []) + [
                ("speech", "%s", "speech"), ("system", "%s", "system"),
                ("latency / slowest pose (s)", "%.3f / %.3f", ("latency_s", "latest_s")),
                ("jerk (cm/s^3)", "%.0f", "jerk"), ("x offline (band)", "%.2f (%s)", ("jerk_ratio", "jerk_band")),
                ("acceleration", "%.0f", "acceleration"),
                ("x offline (band)", "%.2f (%s)", ("acceleration_ratio", "acceleration_band")),
                ("wrist speed (cm/s)", "%.1f", "wrist_speed"),
                ("x offline (band)", "%.2f (%s)", ("wrist_speed_ratio", "wrist_speed_band")),
                ("4-15 Hz power", "%.0f", "band_power"),
                ("x offline (band)", "%.2f (%s)", ("band_power_ratio", "band_power_band")),
                ("gesture share", "%.3f", "share"), ("label runs / min", "%.1f", "runs_per_min")])
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Does the motion follow the voice? Loudness - wrist speed correlation of generated motion on speech the model
never saw, for every annotation scheme and with/without beat timing, next to the real take and mismatched audio.

For each direction (train on one ZEGGS take, test on the other's speech):
  * ground truth      the test take's own mocap against its own speech
  * mismatched audio  the test take's mocap against the training take's speech (no synchrony; the floor)
  * direct mapping    ridge regression speech features -> poses (scripts/eval/baselines.py)
  * <scheme> [+ beat] our pipeline trained with that annotation scheme (wrist-height = the paper's), with or
                      without beat timing (synth/beat_warp.h); mean over --seeds variation seeds
  * activity oracle   the activity model driven by the test take's true activity labels (what a perfect CRF
                      would give), without and with beat timing: separates the label model from the synthesis
Metrics (definitions in docs/evaluation.md, "Timing"):
  * corr      Pearson correlation of loudness (RMS dB at 15 fps, 0.2 s moving average) with the mean speed of the
              two wrists (15 fps), best lag 0..5 frames with motion behind speech
  * in-speech the same, over the frames where the test speaker is speaking only (the speech-activity flag of the
              features): speech vs pause no longer counts, only timing within speech (what beat timing is for)
  * speed     mean wrist speed, cm/s, and its ratio to the ground truth's
  * beat      beat alignment score (BEAT/EMAGE; as scripts/evaluate.py) against the speech onsets
  * labels    agreement of the CRF's labels with the test take's true labels (accuracy, kappa)
Hyperparameters of the schemes (activity thresholds: the motion-only take) and of beat timing were not tuned
on these test takes.

Usage: python3 scripts/evaluate_timing.py [--out out/timing] [--seeds 3] [--reuse-models]
Module and data: as scripts/repo.py finds them (COVERBAL_MODULE_DIR / build/native of this checkout,
COVERBAL_SHARED_DATA / ../shared/data).
"""
import argparse
import json
import os
import sys
import time

import numpy as np

import repo  # noqa: E402  (scripts/repo.py: this checkout's paths and the _coverbal loader)

ROOT = repo.ROOT

from eval import metrics as M  # noqa: E402
from eval import baselines as B  # noqa: E402
from eval import training  # noqa: E402
from eval.audio import audio_onsets, read_audio_mono  # noqa: E402
from evaluate import canonical as _canonical  # noqa: E402  (the common frame of scripts/evaluate.py)

RATE = 15.0          # the correlation's frame rate (the definition)
OUT_FPS = 30.0       # generated motion, beat alignment
MAX_LAG = 5          # frames, motion behind speech
WRISTS = ["LeftHand", "RightHand"]
BEAT_JOINTS = ["RightHand", "LeftHand", "RightForeArm", "LeftForeArm"]
DIRECTIONS = [("001_Neutral_0", "003_Neutral_2"), ("003_Neutral_2", "001_Neutral_0")]


def loudness_db(path, frames, fps=RATE, smooth_s=0.2):
    """RMS dB of windows of 1/fps s centred on each frame time k/fps, then a centred moving average of
    round(smooth_s * fps) frames (3 at 15 fps). [frames]."""
    x, rate = read_audio_mono(path)
    half = int(round(rate / fps / 2))
    out = np.full(frames, -200.0)
    for k in range(frames):
        c = int(round(k * rate / fps))
        w = x[max(0, c - half):c + half]
        if len(w):
            out[k] = 20 * np.log10(np.sqrt(np.mean(w ** 2)) + 1e-10)
    n = max(1, int(round(smooth_s * fps)))
    kernel = np.ones(n) / n
    padded = np.pad(out, (n // 2, n - 1 - n // 2), mode="edge")
    return np.convolve(padded, kernel, mode="valid")


def wrist_speed(cb, motion):
    """Mean speed of the two wrists (cm/s) at RATE: [F]."""
    m = cb.resample(motion, RATE)
    names = m.joint_names
    P = np.asarray(cb.world_positions(m))[:, [names.index(j) for j in WRISTS], :]
    return M.central_speed(P, RATE).mean(axis=1)


def best_lag_correlation(loud, speed, max_lag=MAX_LAG, mask=None):
    """max over lag in 0..max_lag of corr(loud[t], speed[t + lag]) over the t with mask[t] (all if None);
    returns (corr, lag)."""
    T = min(len(loud), len(speed))
    if mask is not None:
        T = min(T, len(mask))
    best = (-2.0, 0)
    for lag in range(max_lag + 1):
        a, b = loud[:T - lag], speed[lag:T]
        if mask is not None:
            keep = np.asarray(mask[:T - lag], dtype=bool)
            a, b = a[keep], b[keep]
        c = float(np.corrcoef(a, b)[0, 1])
        best = max(best, (c, lag))
    return best


def canonical(cb, motion, skeleton, joints, fps):
    return _canonical(cb, motion, skeleton, joints, fps)[0]


def beat_positions(cb, motion):
    names = motion.joint_names
    return np.asarray(cb.world_positions(motion))[:, [names.index(j) for j in BEAT_JOINTS], :]


def train_or_reuse(cb, args, train, scheme, log):
    path = os.path.join(args.out, f"model_{train}_{scheme}.cvb")
    if args.reuse_models and os.path.exists(path):
        log(f"reusing {path}")
    else:
        d = args.data
        t0 = time.time()
        model = cb.train_model([(os.path.join(d, train + ".bvh"), os.path.join(d, train + ".wav"))],
                               annotation=cb.AnnotationConfig(scheme=scheme),
                               gpdm=training.gpdm_config(cb, args.inducing, args.iterations))
        model.save(path)
        log(f"trained {scheme} on {train} in {time.time() - t0:.0f} s")
    return cb.load_model(path)


def run_direction(cb, args, train, test, log):
    d = args.data
    te_bvh, te_wav, tr_wav = (os.path.join(d, test + ".bvh"), os.path.join(d, test + ".wav"),
                              os.path.join(d, train + ".wav"))
    schemes = [name for name, _, _ in cb.annotation_schemes()]  # the paper's first
    models = {s: train_or_reuse(cb, args, train, s, log) for s in schemes}
    ref = models[schemes[0]]
    joints = list(ref.pose_joints)
    gt = canonical(cb, cb.resample(cb.read_bvh(te_bvh), OUT_FPS), ref.skeleton, joints, OUT_FPS)
    T = int(gt.frames * RATE / OUT_FPS)
    loud = loudness_db(te_wav, T)
    speaking = np.asarray(cb.compute_features(te_wav, RATE)["speaking"], dtype=bool)
    onsets = audio_onsets(te_wav)
    P_train = beat_positions(cb, canonical(cb, cb.resample(cb.read_bvh(os.path.join(d, train + ".bvh")), OUT_FPS),
                                           ref.skeleton, joints, OUT_FPS))
    speed_scale = M.central_speed(P_train, OUT_FPS).mean(axis=0)
    order = max(1, int(round(0.233 * OUT_FPS)))

    def beat(motion):
        P = beat_positions(cb, motion)
        on = onsets[onsets < len(P) / OUT_FPS]
        return M.beat_alignment_motion(on, P, OUT_FPS, 0.3, order, 0.3, speed_scale)

    gt_speed = wrist_speed(cb, gt)
    rows = {}

    def add(name, motions, label_agreement=None):
        corr, lags, speeds, beats, within = [], [], [], [], []
        for m in motions:
            s = wrist_speed(cb, m)
            c, lag = best_lag_correlation(loud, s)
            corr.append(c)
            lags.append(lag)
            within.append(best_lag_correlation(loud, s, mask=speaking)[0])
            speeds.append(float(s[:T].mean()))
            beats.append(beat(m))
        rows[name] = {"corr": float(np.mean(corr)), "corr_min": float(np.min(corr)), "corr_max": float(np.max(corr)),
                      "lags": lags, "in_speech": float(np.mean(within)), "speed": float(np.mean(speeds)), "speed_ratio": float(np.mean(speeds) / gt_speed[:T].mean()),
                      "beat": float(np.mean(beats)), "samples": len(corr)}
        if label_agreement is not None:
            rows[name]["labels"] = label_agreement
        log(f"  {name:28s} corr {rows[name]['corr']:+.3f} [{rows[name]['corr_min']:+.3f}, {rows[name]['corr_max']:+.3f}]"
            f"  in speech {rows[name]['in_speech']:+.3f}"
            f"  speed x{rows[name]['speed_ratio']:.2f}  beat {rows[name]['beat']:.3f}")

    add("ground truth", [gt])
    mism_loud = loudness_db(tr_wav, T)
    c, lag = best_lag_correlation(mism_loud, gt_speed)
    tr_speaking = np.asarray(cb.compute_features(tr_wav, RATE)["speaking"], dtype=bool)
    rows["mismatched audio"] = {"corr": c, "lags": [lag], "speed": float(gt_speed[:T].mean()), "speed_ratio": 1.0,
                                "in_speech": best_lag_correlation(mism_loud, gt_speed, mask=tr_speaking)[0],
                                "beat": float("nan"), "samples": 1}
    log(f"  {'mismatched audio':28s} corr {c:+.3f}  in speech {rows['mismatched audio']['in_speech']:+.3f}")

    # direct mapping (as scripts/evaluate.py)
    f_tr = np.asarray(cb.compute_features(tr_wav, ref.fps)["normalized"])
    y_tr, _ = cb.pose_vectors(cb.resample(cb.read_bvh(os.path.join(d, train + ".bvh")), ref.fps), joints)
    n = min(len(f_tr), len(y_tr))
    dm = B.DirectMapping().fit([f_tr[:n]], [np.asarray(y_tr)[:n]])
    f_te = np.asarray(cb.compute_features(te_wav, ref.fps)["normalized"])
    add("direct mapping", [cb.resample(cb.motion_from_pose_vectors(ref.skeleton, dm.predict(f_te), joints, ref.fps), OUT_FPS)])

    samples, rate = read_audio_mono(te_wav)
    samples = np.ascontiguousarray(samples, dtype=np.float32)
    for scheme in schemes:
        model = models[scheme]
        true_labels = np.asarray(cb.annotate(cb.resample(gt, model.fps), scheme=scheme)["labels"])
        for beat_timing in (False, True):
            gens = [cb.generate(model, te_wav, fps=OUT_FPS, seed=s, beat_timing=beat_timing) for s in range(args.seeds)]
            agree = M.label_agreement(true_labels, np.asarray(gens[0]["labels"]))
            name = scheme + (" + beat timing" if beat_timing else "")
            add(name, [g["motion"] for g in gens], {k: agree[k] for k in ("accuracy", "kappa")})
        if scheme == "activity":
            L = len(gens[0]["labels"])
            labels = list(map(int, np.pad(true_labels, (0, max(0, L - len(true_labels))), mode="edge")[:L]))
            for beat_timing in (False, True):
                gens = [cb.generate_from_labels(model, labels, fps=OUT_FPS, seed=s, beat_timing=beat_timing,
                                                audio_samples=samples, sample_rate=rate) for s in range(args.seeds)]
                add("activity oracle" + (" + beat timing" if beat_timing else ""), [g["motion"] for g in gens])
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=repo.shared_data("zeggs"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "timing"))
    ap.add_argument("--seeds", type=int, default=3)
    training.add_arguments(ap)
    ap.add_argument("--reuse-models", action="store_true")
    args = ap.parse_args()
    if not os.path.isdir(args.data):
        sys.exit(f"evaluate_timing: no ZEGGS data in {args.data}")
    os.makedirs(args.out, exist_ok=True)
    cb = repo.load_native()
    t0 = time.time()
    results = {}
    for train, test in DIRECTIONS:
        print(f"[{train} -> {test}]", flush=True)
        results[f"{train}->{test}"] = run_direction(cb, args, train, test, lambda s: print(s, flush=True))
    names = list(next(iter(results.values())).keys())
    lines = ["| system | " + " | ".join(f"corr {k.split('->')[0][:3]}→{k.split('->')[1][:3]}" for k in results) +
             " | in speech | wrist speed / real | beat alignment | label kappa |", "|---" * (len(results) + 5) + "|"]
    for n in names:
        rs = [results[k][n] for k in results]
        corr = " | ".join(f"{r['corr']:.2f}" + (f" ({r['corr_min']:.2f}–{r['corr_max']:.2f})" if r["samples"] > 1 else "")
                          for r in rs)
        speed = " / ".join(f"{r['speed_ratio']:.2f}" for r in rs)
        within = " / ".join(f"{r['in_speech']:.2f}" for r in rs)
        beat = " / ".join("–" if np.isnan(r["beat"]) else f"{r['beat']:.3f}" for r in rs)
        kappa = " / ".join(f"{r['labels']['kappa']:.2f}" if "labels" in r else "–" for r in rs)
        lines.append(f"| {n} | {corr} | {within} | {speed} | {beat} | {kappa} |")
    table = "\n".join(lines)
    with open(os.path.join(args.out, "timing.json"), "w") as f:
        json.dump({"results": results, "seconds": time.time() - t0, "settings": vars(args)}, f, indent=1)
    with open(os.path.join(args.out, "timing.md"), "w") as f:
        f.write(table + "\n")
    print(table)
    print(f"evaluate_timing: {time.time() - t0:.0f} s; wrote {args.out}/timing.md and timing.json")


if __name__ == "__main__":
    main()

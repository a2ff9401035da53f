#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Chooses the speech model's CRF regularisation (l2) and training augmentation by cross-validation inside the
training take, scoring each candidate on held-out blocks of that take in clean and degraded copies
(scripts/eval/degrade.py: its own noise, rooms and pitch shifter, not the core's augmentation), so the setting that
survives other recording conditions is found without ever looking at the test take.

For each training take: the take is cut into --folds contiguous blocks (BVH and WAV, written to a temporary
folder); for each candidate (l2, augmentation) and each fold, the speech half is trained on the other blocks through the same
train_model code path as `coverbal train` (motion kept from a base model), and the held-out block's speech, clean
and through each condition of --conditions, is labelled by generate_samples; the score is the balanced accuracy
against the block's own wrist-height annotation, averaged over folds and conditions. Prints a table per take
and the choice: the best mean (l2 and augmentation), and the one-standard-error choice (the largest l2 within one
SE of the best, with the best's augmentation).

usage: scripts/crf_robust_cv.py [--takes 001_Neutral_0,003_Neutral_2] [--folds 4] [--l2 1e-3,1e-2,3e-2,1e-1,3e-1]
                                [--augment "none;standard"] [--variants "crf.observation.bins=4;..."]
                                [--out out/crf_robust_cv]
"""
import argparse
import json
import os
import shutil
import sys
import tempfile
import wave

import numpy as np

import repo
from eval import degrade
from eval.metrics import balanced_accuracy
from eval.audio import read_audio_mono

CV_CONDITIONS = [  # a spread of the evaluated kinds at other levels than the evaluation's (and the augmentation's)
    ("clean", None),
    ("white noise 25 dB", lambda x, r: degrade.add_noise(x, r, 25, "white", 11)),
    ("pink noise 20 dB", lambda x, r: degrade.add_noise(x, r, 20, "pink", 12)),
    ("room RT60 0.5 s", lambda x, r: degrade.reverberate(x, r, 0.5, 13)),
    ("pitch +3 semitones", lambda x, r: degrade.pitch_shift(x, r, 3)),
    ("pitch -3 semitones", lambda x, r: degrade.pitch_shift(x, r, -3)),
]
# --harsh adds the lower end of the range (10-30 dB SNR), still at levels nobody reports on.
HARSH_CONDITIONS = [
    ("white noise 14 dB", lambda x, r: degrade.add_noise(x, r, 14, "white", 14)),
    ("pink noise 11 dB", lambda x, r: degrade.add_noise(x, r, 11, "pink", 15)),
    ("brown noise 9 dB", lambda x, r: degrade.add_noise(x, r, 9, "brown", 16)),
]


def write_wav(path, x, rate):
    pcm = np.clip(np.round(np.asarray(x) * 32767), -32768, 32767).astype("<i2")
    with wave.open(path, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(int(rate))
        w.writeframes(pcm.tobytes())


def cut_blocks(cb, data, take, folds, tmp):
    """[(bvh, wav, samples, rate)] of `folds` contiguous blocks of the take (motion and audio cut together)."""
    motion = cb.read_bvh(os.path.join(data, take + ".bvh"))
    x, rate = read_audio_mono(os.path.join(data, take + ".wav"))
    seconds = min(motion.frames / motion.fps, len(x) / rate)
    edges = np.linspace(0.0, seconds, folds + 1)
    blocks = []
    for k in range(folds):
        a, b = edges[k], edges[k + 1]
        fa, fb = int(round(a * motion.fps)), int(round(b * motion.fps))
        bvh, wav = os.path.join(tmp, "%s_%d.bvh" % (take, k)), os.path.join(tmp, "%s_%d.wav" % (take, k))
        part = cb.read_bvh(os.path.join(data, take + ".bvh"))
        part.channels = np.ascontiguousarray(np.asarray(motion.channels)[fa:fb])
        cb.write_bvh(bvh, part)
        samples = x[int(round(a * rate)): int(round(a * rate)) + int(round((fb - fa) / motion.fps * rate))]
        write_wav(wav, samples, rate)
        blocks.append((bvh, wav, samples, rate))
    return blocks


def candidate_key(l2, augment, variant=None):
    return "l2 %g, augment %s" % (l2, augment) + ("" if not variant else ", %s" % variant)


def apply_variant(opts, variant):
    """Sets 'path=value,...' assignments on TrainOptions (e.g. 'crf_input=values+speaking,crf.observation.bins=4');
    values are parsed as int, float or kept as text. Nested settings are copied, changed and set back."""
    for item in filter(None, (v.strip() for v in (variant or "").split(","))):
        path, _, text = item.partition("=")
        value = text
        for kind in (int, float):
            try:
                value = kind(text)
                break
            except ValueError:
                pass
        names = path.split(".")
        chain = [opts]
        for n in names[:-1]:
            chain.append(getattr(chain[-1], n))
        setattr(chain[-1], names[-1], value)
        for parent, n, child in reversed(list(zip(chain[:-1], names[:-1], chain[1:]))):
            setattr(parent, n, child)
    return opts


def cv_take(cb, data, take, folds, l2s, augments, log, variants=(None,)):
    tmp = tempfile.mkdtemp(prefix="coverbal_crf_cv_")
    try:
        blocks = cut_blocks(cb, data, take, folds, tmp)
        truths = [np.asarray(cb.annotate_bvh(b[0], fps=15.0)["labels"]) for b in blocks]
        degraded = [[(name, b[2] if f is None else f(b[2], b[3])) for name, f in CV_CONDITIONS] for b in blocks]
        # The motion half does not change the labels: a small motion-only model of the first block stands in.
        base = cb.train_model([(blocks[0][0], "")], gpdm=cb.GpdmConfig(latent_dim=9, inducing_points=50,
                                                                       lbfgs=cb.LbfgsParams(max_iterations=5)))
        scores = {}
        for variant, augment, l2 in [(i, a, v) for i in variants for a in augments for v in l2s]:
            per_fold, agreements, shifts = [], [], []
            for k in range(folds):
                opts = cb.TrainOptions(augment=cb.AugmentConfig(spec=augment))
                apply_variant(opts, variant)
                crf = opts.crf
                crf.l2 = l2
                opts.crf = crf
                train = [(b[0], b[1]) for j, b in enumerate(blocks) if j != k]
                model = cb.train_model(train, options=opts, keep_motion_from=base)
                fold, agree, shift, clean = {}, {}, {}, None
                for name, y in degraded[k]:
                    labels = np.asarray(cb.generate_samples(model, np.ascontiguousarray(y, np.float32),
                                                            float(blocks[k][3]), fps=15.0)["labels"])
                    n = min(len(labels), len(truths[k]))
                    fold[name] = balanced_accuracy(truths[k][:n], labels[:n])
                    if clean is None:
                        clean = labels
                    m = min(len(labels), len(clean))
                    agree[name] = float(np.mean(labels[:m] == clean[:m]))
                    shift[name] = float(abs(np.mean(labels[:m] > 0) - np.mean(clean[:m] > 0)))
                per_fold.append(fold)
                agreements.append(agree)
                shifts.append(shift)
            mean_per_fold = [np.mean(list(f.values())) for f in per_fold]
            key = candidate_key(l2, augment, variant)
            scores[key] = {"l2": l2, "augment": augment, "variant": variant, "mean": float(np.mean(mean_per_fold)),
                           "se": float(np.std(mean_per_fold, ddof=1) / np.sqrt(folds)),
                           "clean": float(np.mean([f["clean"] for f in per_fold])),
                           "conditions": {name: float(np.mean([f[name] for f in per_fold]))
                                          for name, _ in CV_CONDITIONS},
                           # label agreement with the clean run of the same block, and the gesture share's
                           # change (the robustness measures), worst condition over the fold mean
                           "worst_agreement": float(min(np.mean([a[name] for a in agreements])
                                                        for name, _ in CV_CONDITIONS[1:])),
                           "worst_share_shift": float(max(np.mean([d[name] for d in shifts])
                                                          for name, _ in CV_CONDITIONS[1:]))}
            log("%s %-32s CV balanced accuracy %.3f +- %.3f (clean %.3f), worst agreement %.3f, worst share "
                "shift %.3f" % (take, key, scores[key]["mean"], scores[key]["se"], scores[key]["clean"],
                                scores[key]["worst_agreement"], scores[key]["worst_share_shift"]))
        best = max(scores.values(), key=lambda c: c["mean"])
        within = [c for c in scores.values() if c["augment"] == best["augment"] and c["variant"] == best["variant"]
                  and c["mean"] >= best["mean"] - best["se"]]
        one_se = max(within, key=lambda c: c["l2"])
        pick = lambda c: {"l2": c["l2"], "augment": c["augment"], "variant": c["variant"]}
        return {"scores": scores, "best": pick(best), "one_se": pick(one_se)}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=repo.shared_data("zeggs"))
    ap.add_argument("--takes", default="001_Neutral_0,003_Neutral_2")
    ap.add_argument("--folds", type=int, default=4)
    ap.add_argument("--l2", default="1e-3,1e-2,3e-2,1e-1,3e-1")
    ap.add_argument("--augment", default="none",
                    help="';'-separated augmentation candidates (AugmentConfig specs, e.g. 'none;standard')")
    ap.add_argument("--variants", help="';'-separated further candidates, each 'path=value,...' on TrainOptions "
                                       "(e.g. 'crf.observation.bins=4;crf_input=values+speaking'); default: none")
    ap.add_argument("--harsh", action="store_true", help="also score the harsher noise levels (HARSH_CONDITIONS)")
    ap.add_argument("--out", default=os.path.join(repo.ROOT, "out", "crf_robust_cv"))
    args = ap.parse_args(argv)
    takes = args.takes.split(",")
    for t in takes:
        for ext in (".bvh", ".wav"):
            if not os.path.exists(os.path.join(args.data, t + ext)):
                print("crf_robust_cv: skipped, shared data not found: %s" % os.path.join(args.data, t + ext),
                      file=sys.stderr)
                return 0
    if args.harsh:
        CV_CONDITIONS.extend(HARSH_CONDITIONS)
    cb = repo.load_native()
    l2s = [float(v) for v in args.l2.split(",")]
    os.makedirs(args.out, exist_ok=True)
    augments = [a.strip() for a in args.augment.split(";") if a.strip()]
    variants = [None] if not args.variants else [v.strip() for v in args.variants.split(";")]
    results = {t: cv_take(cb, args.data, t, args.folds, l2s, augments, lambda s: print(s, flush=True), variants)
               for t in takes}
    with open(os.path.join(args.out, "results.json"), "w") as fh:
        json.dump(results, fh, indent=1, default=str)
    for t, r in results.items():
        print("%s: best %s; one-SE %s" % (t, candidate_key(**r["best"]), candidate_key(**r["one_se"])))
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""How the speech half holds up in other recording conditions: trains on one shared take and tests on the other
(both ways), then runs the test take's speech through every condition of scripts/eval/degrade.py (noise of three
colours and levels, rooms, telephone band, gain, codecs, pitch) and measures, per condition:

  share       frames labelled gesture by the model's CRF
  agree       frames whose label equals the clean run's
  bal. acc.   balanced accuracy against the test take's own wrist-height annotation
  wrist       the generated motion's mean wrist speed over the real test take's (same speaker, same skeleton)

and the same share / agreement / balanced accuracy for two per-frame baselines trained on the same take's
features (an RBF SVM and a random forest on a window of 3 frames, class weights balanced, fixed settings: nothing
is tuned on the test take). Writes results.json and results.md under --out.

usage: scripts/evaluate_robustness.py [--out out/robustness] [--iterations 150] [--inducing 200]
                                      [--reuse-models] [--gesture-amount X] [--only white,room,...]
                                      [--no-baselines] [--crf-l2 X|cv] [--augment SPEC|cv]
                                      [--crf-cv results.json] [--crf-cv-pick best|one_se]
ZEGGS data is CC BY-NC-ND: read only; outputs are statistics in out/ (gitignored).
"""
import argparse
import json
import os
import sys
import time
import zlib

import numpy as np

import repo
from eval import degrade
from eval import training
from eval.baselines import context_window
from eval.metrics import balanced_accuracy
from eval.audio import read_audio_mono

PAIRS = [("001_Neutral_0", "003_Neutral_2"), ("003_Neutral_2", "001_Neutral_0")]
OUT_FPS = 30.0
WRISTS = ["RightHand", "LeftHand"]


def mean_wrist_speed(cb, motion):
    names = list(motion.joint_names)
    P = np.asarray(cb.world_positions(motion))[:, [names.index(j) for j in WRISTS], :]
    return float(np.linalg.norm(np.diff(P, axis=0), axis=2).mean() * motion.fps)


def speech_inputs(cb, samples, rate, fps):
    """The baselines' inputs: the 9 features and the speaking flag, per frame at fps."""
    f = cb.compute_features_samples(np.ascontiguousarray(samples, np.float32), float(rate), fps=fps)
    return np.column_stack([np.asarray(f["values"]), np.asarray(f["speaking"], float)])


def baselines(seed=0):
    from sklearn.ensemble import RandomForestClassifier
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC
    return {
        "svm-rbf": make_pipeline(StandardScaler(), SVC(kernel="rbf", gamma="scale", C=1.0, class_weight="balanced",
                                                       random_state=seed)),
        "random-forest": RandomForestClassifier(n_estimators=200, min_samples_leaf=5, class_weight="balanced",
                                                random_state=seed, n_jobs=1),
    }


def cv_choice(args, train):
    """The choice of scripts/crf_robust_cv.py for a training take ({l2, augment}; its results.json, chosen inside
    the training take only; --crf-cv-pick: the best mean or the one-standard-error rule)."""
    with open(args.crf_cv) as fh:
        cv = json.load(fh)
    if train not in cv:
        raise SystemExit("evaluate_robustness: %s has no cross-validation result for %s (run scripts/crf_robust_cv.py)"
                         % (args.crf_cv, train))
    pick = cv[train][args.crf_cv_pick]
    return pick if isinstance(pick, dict) else {"l2": float(pick), "augment": "none"}  # older results: l2 only


def crf_l2_for(args, train):
    """The CRF l2 for a training take: None (the default), a number, or 'cv' (cv_choice)."""
    if args.crf_l2 is None:
        return None
    if args.crf_l2 != "cv":
        return float(args.crf_l2)
    return float(cv_choice(args, train)["l2"])


def augment_for(args, train):
    """The speech augmentation for a training take: None (the core's default), a spec, or 'cv' (cv_choice)."""
    if args.augment is None:
        return None
    if args.augment != "cv":
        return args.augment
    return cv_choice(args, train)["augment"]


def train_or_load(cb, args, train, log):
    l2 = crf_l2_for(args, train)
    augment = augment_for(args, train)
    tag = ("" if l2 is None else "_l2_%g" % l2) + ("" if augment is None else "_aug_%08x" % (zlib.crc32(augment.encode())))
    path = os.path.join(args.out, "model_%s%s.cvb" % (train, tag))
    if args.reuse_models and os.path.exists(path):
        log("%s: reusing %s" % (train, path))
    else:
        log("%s: training (Q = 9, 15 fps, sparse M = %d, %d iterations, CRF l2 %s, augmentation %s)"
            % (train, args.inducing, args.iterations, "default" if l2 is None else "%g" % l2,
               "default" if augment is None else augment))
        opts = cb.TrainOptions(gpdm=training.gpdm_config(cb, args.inducing, args.iterations))
        if l2 is not None:
            crf = opts.crf
            crf.l2 = l2
            opts.crf = crf
        if augment is not None:
            opts.augment = cb.AugmentConfig(spec=augment)
        model = cb.train_model([(os.path.join(args.data, train + ".bvh"), os.path.join(args.data, train + ".wav"))],
                               options=opts)
        model.save(path)
    return cb.load_model(path)


def run_direction(cb, args, train, test, conditions, log):
    model = train_or_load(cb, args, train, log)
    fps = model.fps
    x, rate = read_audio_mono(os.path.join(args.data, test + ".wav"))
    truth = np.asarray(cb.annotate_bvh(os.path.join(args.data, test + ".bvh"), fps=fps)["labels"])
    real_speed = mean_wrist_speed(cb, cb.resample(cb.read_bvh(os.path.join(args.data, test + ".bvh")), OUT_FPS))
    fitted = {}
    if not args.no_baselines:
        tr_x, tr_rate = read_audio_mono(os.path.join(args.data, train + ".wav"))
        tr_in = speech_inputs(cb, tr_x, tr_rate, fps)
        tr_truth = np.asarray(cb.annotate_bvh(os.path.join(args.data, train + ".bvh"), fps=fps)["labels"])
        n = min(len(tr_in), len(tr_truth))
        for name, clf in baselines(args.seed).items():
            fitted[name] = clf.fit(context_window(tr_in[:n], 1), tr_truth[:n])
    rows, clean = [], {}
    for name, level, apply in [("clean", "", None)] + conditions:
        t0 = time.time()
        y = x if apply is None else apply(x, rate, args.seed)
        g = cb.generate_samples(model, np.ascontiguousarray(y, np.float32), float(rate), fps=OUT_FPS, seed=args.seed,
                                gesture_amount=args.gesture_amount)
        labels = np.asarray(g["labels"])
        systems = {"crf (pipeline)": labels}
        if fitted:
            inputs = context_window(speech_inputs(cb, y, rate, fps), 1)
            for b, clf in fitted.items():
                systems[b] = clf.predict(inputs)
        row = {"condition": name, "level": level, "seconds": 0.0, "wrist": mean_wrist_speed(cb, g["motion"]) / real_speed}
        for system, pred in systems.items():
            if apply is None:
                clean[system] = pred
            n = min(len(pred), len(truth), len(clean[system]))
            row[system] = {"share": float(np.mean(pred[:n] > 0)),
                           "agree": float(np.mean(pred[:n] == clean[system][:n])),
                           "balanced_accuracy": balanced_accuracy(truth[:n], pred[:n])}
        row["seconds"] = time.time() - t0
        rows.append(row)
        c = row["crf (pipeline)"]
        log("%s -> %s  %-12s %-18s share %.2f agree %.2f bal.acc %.2f wrist %.2f" % (
            train[:3], test[:3], name, level, c["share"], c["agree"], c["balanced_accuracy"], row["wrist"]))
    return rows


def markdown(results, systems, settings):
    out = ["# Robustness of the speech half to recording conditions", "", settings, ""]
    for direction, rows in results.items():
        out += ["## %s" % direction, ""]
        head = "| condition | level | wrist speed / real |"
        sep = "|---|---|---|"
        for s in systems:
            head += " %s share | agree | bal. acc. |" % s
            sep += "---|---|---|"
        out += [head, sep]
        for r in rows:
            line = "| %s | %s | %.2f |" % (r["condition"], r["level"] or "–", r["wrist"])
            for s in systems:
                c = r[s]
                line += " %.2f | %.2f | %.2f |" % (c["share"], c["agree"], c["balanced_accuracy"])
            out.append(line)
        out.append("")
    return "\n".join(out) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=repo.shared_data("zeggs"))
    ap.add_argument("--out", default=os.path.join(repo.ROOT, "out", "robustness"))
    training.add_arguments(ap)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--reuse-models", action="store_true", help="load OUT/model_<train>.cvb if it exists")
    ap.add_argument("--gesture-amount", type=float, default=0.0, help="Gesture Amount for the pipeline's labels")
    ap.add_argument("--only", help="comma-separated condition names (e.g. 'white noise,room')")
    ap.add_argument("--no-baselines", action="store_true", help="skip the SVM and random forest")
    ap.add_argument("--crf-l2", help="CRF L2 weight: a number, or 'cv' for the choice of scripts/crf_robust_cv.py "
                                     "on each training take (default: the core's default)")
    ap.add_argument("--augment", help="speech augmentation: an AugmentConfig spec ('none', 'standard', ...), or 'cv' "
                                      "for the choice of scripts/crf_robust_cv.py (default: the core's default)")
    ap.add_argument("--crf-cv", default=os.path.join(repo.ROOT, "out", "crf_robust_cv", "results.json"),
                    help="results of scripts/crf_robust_cv.py (for --crf-l2 cv)")
    ap.add_argument("--crf-cv-pick", choices=["best", "one_se"], default="best",
                    help="which choice of the cross-validation (best mean, or the largest l2 within one SE)")
    args = ap.parse_args(argv)
    for train, test in PAIRS:
        for f in (train + ".bvh", train + ".wav", test + ".bvh", test + ".wav"):
            if not os.path.exists(os.path.join(args.data, f)):
                print("evaluate_robustness: skipped, shared data not found: %s" % os.path.join(args.data, f),
                      file=sys.stderr)
                return 0
    conditions = degrade.CONDITIONS
    if args.only:
        wanted = [w.strip() for w in args.only.split(",")]
        conditions = [c for c in conditions if c[0] in wanted]
    os.makedirs(args.out, exist_ok=True)
    cb = repo.load_native()
    t_start = time.time()

    def log(s):
        print("[%6.1f s] %s" % (time.time() - t_start, s), flush=True)

    results = {}
    for train, test in PAIRS:
        results["%s → %s" % (train[:3], test[:3])] = run_direction(cb, args, train, test, conditions, log)
    systems = ["crf (pipeline)"] + ([] if args.no_baselines else ["svm-rbf", "random-forest"])
    crf = "CRF defaults" if args.crf_l2 is None else "CRF l2 " + ", ".join(
        "%g (%s)" % (crf_l2_for(args, t), t[:3]) for t, _ in PAIRS) + (" from cross-validation inside each training take"
                                                                       if args.crf_l2 == "cv" else "") + (" (%s)" % args.crf_cv_pick if args.crf_l2 == "cv" else "")
    augment = "speech augmentation: core default (%s)" % cb.TrainOptions().augment.spec if args.augment is None else (
        "speech augmentation " + "; ".join("%s (%s)" % (augment_for(args, t), t[:3]) for t, _ in PAIRS) +
        (" from cross-validation inside each training take (%s)" % args.crf_cv_pick if args.augment == "cv" else ""))
    settings = ("Train on one take, test on the other; GPDM Q = 9, sparse M = %d, %d iterations; %s; %s; "
                "gesture amount %g; seed %d; %.0f s in all." % (args.inducing, args.iterations, crf, augment,
                                                               args.gesture_amount, args.seed, time.time() - t_start))
    with open(os.path.join(args.out, "results.json"), "w") as fh:
        json.dump({"settings": settings, "results": results}, fh, indent=1)
    with open(os.path.join(args.out, "results.md"), "w") as fh:
        fh.write(markdown(results, systems, settings))
    log("wrote %s" % os.path.join(args.out, "results.md"))
    return 0


if __name__ == "__main__":
    sys.exit(main())

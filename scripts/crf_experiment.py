#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Reproduces Chiu & Marsella (2014), Figure 7: gesture / non-gesture prediction from speech features.

Trains on one ZEGGS take and tests on another (001_Neutral_0 <-> 003_Neutral_2, both directions) at 15 fps:
labels are the automatic wrist-height annotation (_coverbal.annotate_bvh), features the 9-D speech track
(_coverbal.compute_features) plus its `speaking` flag. Compared:

  crf             linear-chain CRF (window, lag, bins, L2 tuned by blocked CV on the training take only)
                  "(1-SE)" rows: every learned method again with the one-standard-error rule (the simplest
                  setting within one standard error of the best CV score) instead of the best CV score
  crf-no-chain    the same features and settings without label transitions (per-frame logistic regression)
  svm-rbf         scikit-learn SVC, RBF kernel, on a window of 3 frames (C, class weight tuned by the same CV)
  random-forest   scikit-learn RandomForestClassifier on the same window (depth, leaf, class weight tuned)
  majority        the training take's majority class
  speaking        the rule "gesture iff speaking" (lag 0), and with the lag chosen by CV on the training take

Reports accuracy, balanced accuracy and per-class F1, writes results.json / results.md and a plot of the
predicted vs true label tracks of one test take. Hyperparameters never see the take whose figures are reported.

usage: scripts/crf_experiment.py [--build DIR] [--out DIR] [--data DIR] [--folds 4] [--quick]
"""
import argparse
import itertools
import json
import os
import time

import numpy as np

import repo

TAKES = ("001_Neutral_0", "003_Neutral_2")
FPS = 15.0
LABELS = ["non-gesture", "gesture"]
ORDER = ["crf", "crf (1-SE)", "crf-no-chain", "crf-no-chain (1-SE)", "svm-rbf", "svm-rbf (1-SE)", "random-forest",
         "random-forest (1-SE)", "majority", "speaking", "speaking-lagged"]


def load_take(cb, data_dir, take):
    feats = cb.compute_features(os.path.join(data_dir, take + ".wav"), fps=FPS)
    ann = cb.annotate_bvh(os.path.join(data_dir, take + ".bvh"), fps=FPS)
    values = np.asarray(feats["values"], dtype=np.float64)
    speaking = np.asarray(feats["speaking"], dtype=np.float64)
    labels = np.asarray(ann["labels"], dtype=np.int64)
    n = min(len(values), len(labels))  # same length by construction (audio and motion start together)
    if abs(len(values) - len(labels)) > 2:
        raise SystemExit(f"{take}: {len(values)} feature frames but {len(labels)} label frames")
    x = np.column_stack([values[:n], speaking[:n]])  # 9 speech features + speaking flag
    return {"x": x, "y": labels[:n], "speaking": speaking[:n].astype(np.int64), "names": list(feats["names"]) + ["speaking"]}


# ---- metrics --------------------------------------------------------------------------------------------
def metrics(y_true, y_pred):
    from sklearn.metrics import accuracy_score, balanced_accuracy_score, f1_score
    f1 = f1_score(y_true, y_pred, labels=[0, 1], average=None, zero_division=0)
    y_pred = np.asarray(y_pred)
    return {
        "gesture_segments": int(np.sum(np.diff(np.concatenate([[0], y_pred])) == 1)),  # runs of predicted gesture
        "accuracy": float(accuracy_score(y_true, y_pred)),
        "balanced_accuracy": float(balanced_accuracy_score(y_true, y_pred)),
        "f1_non_gesture": float(f1[0]),
        "f1_gesture": float(f1[1]),
    }


def balanced(y_true, y_pred):
    from sklearn.metrics import balanced_accuracy_score
    return float(balanced_accuracy_score(y_true, y_pred))


# ---- blocked folds inside the training take -------------------------------------------------------------
def blocked_folds(n, folds):
    """(train segments [(a, b)...], test segment (a, b)) for `folds` contiguous blocks."""
    edges = np.linspace(0, n, folds + 1).astype(int)
    for k in range(folds):
        a, b = edges[k], edges[k + 1]
        train = [(s, e) for s, e in ((0, a), (b, n)) if e - s > 0]
        yield train, (a, b)


# ---- models ---------------------------------------------------------------------------------------------
def crf_config(cb, params):
    """CrfTrainConfig from a grid point {context, lag, bins, l2, transitions}."""
    config = cb.CrfTrainConfig(l2=params["l2"], transitions=params.get("transitions", True),
                               observation=cb.ObservationConfig(context=params["context"], lag=params["lag"],
                                                                bins=params["bins"]))
    config.lbfgs.max_iterations = 300
    return config


def crf_fit(cb, xs, ys, params):
    return cb.crf_train([np.ascontiguousarray(x) for x in xs], [np.ascontiguousarray(y) for y in ys], LABELS,
                        crf_config(cb, params))


def crf_predict(model, x):
    p = model.predict(np.ascontiguousarray(x))
    return np.asarray(p["labels"]), np.asarray(p["marginals"])


def window3(x):
    """[T][3D]: frames t-1, t, t+1 (clamped at the ends)."""
    prev = np.vstack([x[:1], x[:-1]])
    nxt = np.vstack([x[1:], x[-1:]])
    return np.hstack([prev, x, nxt])


def sk_model(kind, params, seed=0):
    from sklearn.ensemble import RandomForestClassifier
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC
    if kind == "svm-rbf":
        return make_pipeline(StandardScaler(), SVC(kernel="rbf", gamma="scale", random_state=seed, **params))
    if kind == "random-forest":
        return RandomForestClassifier(n_estimators=200, random_state=seed, n_jobs=1, **params)
    raise ValueError(kind)


def sk_fit_predict(kind, params, xs, ys, x_test):
    model = sk_model(kind, params)
    model.fit(np.vstack([window3(x) for x in xs]), np.concatenate(ys))
    return model.predict(window3(x_test))


def speaking_rule(speaking, lag):
    """gesture at t iff speaking at t - lag."""
    if lag <= 0:
        return speaking.copy()
    return np.concatenate([np.full(lag, speaking[0]), speaking[:-lag]])


# ---- cross-validated tuning on the training take ---------------------------------------------------------
def cv_scores(fit_predict, take, folds):
    """Balanced accuracy on each held-out block of the training take."""
    scores = []
    for train, (a, b) in blocked_folds(len(take["y"]), folds):
        xs = [take["x"][s:e] for s, e in train]
        ys = [take["y"][s:e] for s, e in train]
        pred = fit_predict(xs, ys, take["x"][a:b])
        scores.append(balanced(take["y"][a:b], pred))
    return np.asarray(scores)


def grid(space):
    keys = list(space)
    for values in itertools.product(*(space[k] for k in keys)):
        yield dict(zip(keys, values))


def tune(name, space, make_fit_predict, complexity, take, folds, log):
    """Two selections from one grid: the best mean CV score, and the one-standard-error rule (Hastie,
    Tibshirani & Friedman, ESL 7.10): the simplest setting whose mean is within one standard error of the
    best. Returns {"best": (params, score), "one_se": (params, score)}."""
    t0 = time.time()
    table = []
    for params in grid(space):
        s = cv_scores(make_fit_predict(params), take, folds)
        table.append((params, float(s.mean()), float(s.std(ddof=1) / np.sqrt(len(s)))))
    best = max(table, key=lambda r: r[1])
    near = [r for r in table if r[1] >= best[1] - best[2]]
    simple = min(near, key=lambda r: (complexity(r[0]), -r[1]))
    log(f"  {name}: best CV balanced accuracy {best[1]:.3f} +- {best[2]:.3f} with {best[0]}; "
        f"1-SE choice {simple[1]:.3f} with {simple[0]} ({time.time() - t0:.1f} s)")
    return {"best": (best[0], best[1]), "one_se": (simple[0], simple[1])}


def crf_complexity(input_dimension):
    def f(p):  # number of state weights per label, then stronger L2 first
        base = input_dimension * (2 + p["bins"])
        return (1 + (2 * p["context"] + 1) * base, -p["l2"])
    return f


def sk_complexity(kind):
    if kind == "svm-rbf":
        return lambda p: (p["C"],)
    return lambda p: (0 if p["max_depth"] is not None else 1, -p["min_samples_leaf"])


def crf_space(quick):
    if quick:
        return {"context": [2, 5], "lag": [0, 2], "bins": [0, 6], "l2": [1e-2]}
    return {"context": [1, 3, 6, 10], "lag": [0, 2, 4, 8], "bins": [0, 6], "l2": [1e-3, 1e-2, 1e-1]}


def sk_space(kind, quick):
    if kind == "svm-rbf":
        return {"C": [1.0] if quick else [0.3, 1.0, 3.0], "class_weight": [None, "balanced"]}
    return {"max_depth": [None] if quick else [None, 8], "min_samples_leaf": [1, 5] if not quick else [5],
            "class_weight": [None, "balanced"]}


# ---- one direction ---------------------------------------------------------------------------------------
def run_direction(cb, train, test, folds, quick, log):
    results, tracks = {}, {}

    def crf_fp(transitions):
        def make(params):
            def fp(xs, ys, x_test):
                model, _ = crf_fit(cb, xs, ys, dict(params, transitions=transitions))
                return crf_predict(model, x_test)[0]
            return fp
        return make

    dim = train["x"].shape[1]
    for name, transitions in (("crf", True), ("crf-no-chain", False)):
        chosen = tune(name, crf_space(quick), crf_fp(transitions), crf_complexity(dim), train, folds, log)
        for selection, suffix in (("best", ""), ("one_se", " (1-SE)")):
            params, score = chosen[selection]
            t0 = time.time()
            model, info = crf_fit(cb, [train["x"]], [train["y"]], dict(params, transitions=transitions))
            train_s = time.time() - t0
            t0 = time.time()
            pred, marg = crf_predict(model, test["x"])
            predict_s = time.time() - t0
            key = name + suffix
            results[key] = metrics(test["y"], pred)
            results[key].update(cv_balanced_accuracy=score, params=params, train_seconds=train_s,
                                predict_seconds=predict_s, iterations=len(info["log"]), stop_reason=info["stop_reason"],
                                seconds_per_iteration=info["seconds"] / max(1, len(info["log"])),
                                agreement_with_speaking_rule=float(np.mean(pred == test["speaking"])))
            tracks[key] = pred
            if transitions:
                tracks[key + " p"] = marg[:, 1]
                results[key]["transition"] = np.asarray(model.transition).tolist()

    for kind in ("svm-rbf", "random-forest"):
        def make(params, kind=kind):
            return lambda xs, ys, x_test: sk_fit_predict(kind, params, xs, ys, x_test)
        chosen = tune(kind, sk_space(kind, quick), make, sk_complexity(kind), train, folds, log)
        for selection, suffix in (("best", ""), ("one_se", " (1-SE)")):
            params, score = chosen[selection]
            pred = sk_fit_predict(kind, params, [train["x"]], [train["y"]], test["x"])
            results[kind + suffix] = metrics(test["y"], pred)
            results[kind + suffix].update(cv_balanced_accuracy=score, params=params,
                                          agreement_with_speaking_rule=float(np.mean(pred == test["speaking"])))
            tracks[kind + suffix] = pred

    majority = int(np.bincount(train["y"], minlength=2).argmax())
    results["majority"] = metrics(test["y"], np.full_like(test["y"], majority))
    results["majority"]["params"] = {"class": LABELS[majority]}

    results["speaking"] = metrics(test["y"], speaking_rule(test["speaking"], 0))
    cv = {lag: float(cv_scores(lambda xs, ys, xt, lag=lag: speaking_rule(xt[:, -1].astype(np.int64), lag),
                               train, folds).mean())
          for lag in range(0, 7)}
    best_lag = max(cv, key=cv.get)
    results["speaking-lagged"] = metrics(test["y"], speaking_rule(test["speaking"], best_lag))
    results["speaking-lagged"].update(params={"lag": best_lag}, cv_balanced_accuracy=cv[best_lag])
    tracks["speaking"] = test["speaking"]
    results["truth_gesture_segments"] = metrics(test["y"], test["y"])["gesture_segments"]
    return results, tracks


def plot_tracks(path, title, y, tracks, fps):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = [("truth (wrist height)", y), ("speaking", tracks["speaking"]), ("CRF", tracks["crf"]),
            ("CRF (1-SE)", tracks["crf (1-SE)"]), ("CRF no chain", tracks["crf-no-chain"]),
            ("SVM (RBF)", tracks["svm-rbf"]), ("random forest", tracks["random-forest"])]
    t = np.arange(len(y)) / fps
    fig, axes = plt.subplots(len(rows), 1, figsize=(14, 1.1 * len(rows) + 0.8), sharex=True)
    for ax, (name, track) in zip(axes, rows):
        ax.fill_between(t, 0, track, step="post", color="tab:blue" if name.startswith("truth") else "tab:orange",
                        alpha=0.8, linewidth=0)
        if name.startswith("CRF") and "no chain" not in name:
            key = "crf" if name == "CRF" else "crf (1-SE)"
            ax.plot(t, tracks[key + " p"], color="black", linewidth=0.6, label="p(gesture)")
            ax.legend(loc="upper right", fontsize=7)
        ax.set_ylim(0, 1.05)
        ax.set_yticks([])
        ax.set_ylabel(name, rotation=0, ha="right", va="center", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def markdown(all_results):
    order = ORDER
    lines = []
    for direction, res in all_results.items():
        lines.append(f"\n### {direction}\n")
        truth_segments = res["truth_gesture_segments"]
        lines.append(f"(true gesture segments: {truth_segments})\n")
        lines.append("| method | accuracy | balanced acc. | F1 non-gesture | F1 gesture | gesture segments | CV bal. acc. (train take) | settings |")
        lines.append("|---|---|---|---|---|---|---|---|")
        for name in order:
            r = res[name]
            cvs = f"{r['cv_balanced_accuracy']:.3f}" if "cv_balanced_accuracy" in r else ""
            lines.append(f"| {name} | {r['accuracy']:.3f} | {r['balanced_accuracy']:.3f} | {r['f1_non_gesture']:.3f} | "
                         f"{r['f1_gesture']:.3f} | {r['gesture_segments']} | {cvs} | {json.dumps(r.get('params', {}))} |")
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", help="CMake build folder holding native/_coverbal*.so (default: see scripts/repo.py)")
    ap.add_argument("--data", default=repo.shared_data("zeggs"))
    ap.add_argument("--out", default=os.path.join(repo.ROOT, "out", "crf_experiment"))
    ap.add_argument("--folds", type=int, default=4, help="blocked CV folds inside the training take")
    ap.add_argument("--quick", action="store_true", help="small grids (smoke test)")
    args = ap.parse_args()
    cb = repo.load_native(args.build)
    os.makedirs(args.out, exist_ok=True)
    log = lambda s: print(s, flush=True)  # noqa: E731

    takes = {t: load_take(cb, args.data, t) for t in TAKES}
    for t, d in takes.items():
        log(f"{t}: {len(d['y'])} frames, gesture {d['y'].mean():.3f}, speaking {d['speaking'].mean():.3f}, "
            f"gesture==speaking {np.mean(d['y'] == d['speaking']):.3f}")

    all_results = {}
    for train_name, test_name in ((TAKES[0], TAKES[1]), (TAKES[1], TAKES[0])):
        direction = f"train {train_name} -> test {test_name}"
        log(direction)
        res, tracks = run_direction(cb, takes[train_name], takes[test_name], args.folds, args.quick, log)
        all_results[direction] = res
        for name in ORDER:
            r = res[name]
            log(f"  {name:21s} acc {r['accuracy']:.3f}  bal {r['balanced_accuracy']:.3f}  "
                f"F1 {r['f1_non_gesture']:.3f}/{r['f1_gesture']:.3f}  segments {r['gesture_segments']}")
        plot_tracks(os.path.join(args.out, f"tracks_test_{test_name}.png"), direction, takes[test_name]["y"], tracks, FPS)
        np.savez_compressed(os.path.join(args.out, f"tracks_test_{test_name}.npz"), truth=takes[test_name]["y"],
                            **{k.replace(" ", "_"): np.asarray(v) for k, v in tracks.items()})

    with open(os.path.join(args.out, "results.json"), "w") as f:
        json.dump(all_results, f, indent=1)
    with open(os.path.join(args.out, "results.md"), "w") as f:
        f.write(markdown(all_results))
    for suffix in ("", " (1-SE)"):
        ok = all(r["crf" + suffix]["balanced_accuracy"] > max(r["svm-rbf" + suffix]["balanced_accuracy"],
                                                              r["random-forest" + suffix]["balanced_accuracy"])
                 for r in all_results.values())
        log(f"CRF{suffix} beats SVM{suffix} and random forest{suffix} on balanced accuracy in both directions: {ok}")
    log(f"wrote {args.out}/results.md, results.json, tracks_test_*.png")


if __name__ == "__main__":
    main()

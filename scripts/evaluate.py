#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Objective evaluation on held-out takes: trains on one take, tests on another (default both ways between the
aligned ZEGGS takes 001_Neutral_0 and 003_Neutral_2), runs every system on the test take's speech, computes the
metrics of scripts/eval/metrics.py and writes a Markdown + HTML report with plots under out/eval/.

Systems: ground truth (the held-out mocap), our full pipeline (the default `capture` decoding), the same with the
paper's GP-mean decoding, the pipeline driven by the held-out take's true labels (both decodings), random segment
selection (labels ignored), linear-blend transitions, direct mapping (ridge regression speech -> poses). See
scripts/eval/baselines.py and docs/evaluation.md for exactly what each one does. Smoothness (jerk, acceleration,
wrist speed, 4-15 Hz wrist-velocity power) is reported as ratios to the held-out capture, all measured on
glitch-free frames (scripts/eval/metrics.py, glitch_free).

Usage: /usr/bin/python3 scripts/evaluate.py [--out out/eval] [--iterations 150] [--inducing 200] [--reuse-models]
                                                    [--early-stopping N]
Module and data: as scripts/repo.py finds them (COVERBAL_MODULE_DIR / build/native of this checkout,
COVERBAL_SHARED_DATA / ../shared/data).
ZEGGS data is CC BY-NC-ND: this script only reads it; outputs are statistics and plots in out/ (gitignored).
"""
import argparse
import html
import importlib.util
import json
import os
import sys
import time

import numpy as np

import repo  # noqa: E402  (scripts/repo.py: this checkout's paths and the _coverbal loader)

ROOT = repo.ROOT

from eval import metrics as M  # noqa: E402
from eval import baselines as B  # noqa: E402
from eval import gaps as G  # noqa: E402
from eval import training  # noqa: E402
from eval.audio import audio_onsets  # noqa: E402

EVAL_JOINTS = ["RightHand", "LeftHand", "RightForeArm", "LeftForeArm"]  # wrists, elbows (joint origins)
SYSTEMS = ["ground truth", "full pipeline", "GP-mean decoding", "true labels", "true labels, GP-mean decoding",
           "random selection", "linear blend", "direct mapping"]
PIPELINES = {"full pipeline", "GP-mean decoding", "true labels", "true labels, GP-mean decoding", "random selection",
             "linear blend"}  # systems made by synthesis: their transition windows are known
SPEED_BIN = 5.0      # cm/s, speed histogram bin width
SPEED_MAX = 400.0    # cm/s, last edge (faster frames fall in the last bin)
BEAT_SIGMA = 0.3     # s, BEAT/EMAGE
BEAT_ORDER_S = 0.233  # s, minima neighbourhood (EMAGE: order 7 frames at 30 fps)
BEAT_MIN_RELATIVE_SPEED = 0.3  # EMAGE: a minimum is a beat only above 0.3 x the training mean joint speed
TAU = 0.1            # s, velocity weight in the (pose, velocity) features


def canonical(cb, motion, skeleton, joints, fps):
    """The motion re-expressed through the model's pose vectors (root heading and translation removed, base
    pose for uncovered joints): every system and the ground truth are measured in this same frame."""
    Y, names = cb.pose_vectors(motion, joints)
    return cb.motion_from_pose_vectors(skeleton, np.asarray(Y), list(names), fps), np.asarray(Y)


def eval_positions(cb, motion):
    names = motion.joint_names
    idx = [names.index(j) for j in EVAL_JOINTS]
    return np.asarray(cb.world_positions(motion))[:, idx, :]


def run_direction(cb, args, train, test, log):
    data = args.data
    tr_bvh, tr_wav = os.path.join(data, train + ".bvh"), os.path.join(data, train + ".wav")
    te_bvh, te_wav = os.path.join(data, test + ".bvh"), os.path.join(data, test + ".wav")
    model_path = os.path.join(args.out, f"model_{train}.cvb")
    timings = {}
    t0 = time.time()
    if args.reuse_models and os.path.exists(model_path):
        log(f"[{train}->{test}] reusing {model_path}")
    else:
        log(f"[{train}->{test}] training on {train} (Q=9, 15 fps, sparse M={args.inducing}, {args.iterations} iterations"
            + (f", early stopping on {args.early_stopping} poses)" if args.early_stopping else ")"))
        lines = []
        model = cb.train_model([(tr_bvh, tr_wav)], log=lines.append, gpdm_validation_poses=args.early_stopping,
                               gpdm=training.gpdm_config(cb, args.inducing, args.iterations))
        model.save(model_path)
        with open(os.path.join(args.out, f"train_{train}.log"), "w") as f:
            f.write("\n".join(lines) + "\n")
    timings["train_s"] = time.time() - t0
    model = cb.load_model(model_path)
    trained = json.loads(model.provenance_json).get("timings", {})
    for key in ("gpdm_seconds", "gpdm_iterations", "gpdm_best_iteration"):
        if key in trained:
            timings[key] = trained[key]
    parts = B.PipelineParts(model)
    joints = list(model.pose_joints)
    fps = args.fps

    # ---- ground truth (test and training takes, canonical frame) ----
    gt_raw = cb.resample(cb.read_bvh(te_bvh), fps)
    gt_motion, _ = canonical(cb, gt_raw, model.skeleton, joints, fps)
    train_motion, _ = canonical(cb, cb.resample(cb.read_bvh(tr_bvh), fps), model.skeleton, joints, fps)

    # ---- full pipeline, step by step ----
    t0 = time.time()
    g = cb.generate(model, te_wav, fps=fps, seed=args.seed)
    timings["generate_s"] = time.time() - t0
    frames_out = g["motion"].frames
    labels = np.asarray(g["labels"])
    syn = B.synthesize(cb, parts, labels, seed=args.seed)
    replay_error = float(np.abs(np.asarray(syn["latent"]) - np.asarray(g["latent"])).max())
    if replay_error > 1e-9:
        raise RuntimeError(f"re-running synthesize does not reproduce generate's latent path (max error {replay_error})")
    Y_full = B.decode(cb, parts, syn, fps, frames_out)
    Y_generated, _ = cb.pose_vectors(g["motion"], joints)
    decode_error = float(np.abs(np.asarray(Y_generated) - Y_full).max())
    mask, windows = B.transition_windows(syn, model.fps, fps, frames_out)

    motions = {"full pipeline": cb.motion_from_pose_vectors(model.skeleton, Y_full, joints, fps),
               "GP-mean decoding": cb.motion_from_pose_vectors(
                   model.skeleton, B.decode(cb, parts, syn, fps, frames_out, "gp-mean"), joints, fps)}
    masks = {"full pipeline": mask, "GP-mean decoding": mask}
    # linear blend: same selection, transitions replaced
    motions["linear blend"] = cb.motion_from_pose_vectors(model.skeleton, B.linear_blend(Y_full, windows), joints, fps)
    masks["linear blend"] = mask
    # random selection: label-shuffled segment table
    syn_r = B.synthesize(cb, parts, labels, seed=args.seed,
                         segments=B.shuffled_segment_labels(parts.segments, seed=args.seed + 1))
    Y_rand = B.decode(cb, parts, syn_r, fps, frames_out)
    motions["random selection"] = cb.motion_from_pose_vectors(model.skeleton, Y_rand, joints, fps)
    masks["random selection"] = B.transition_windows(syn_r, model.fps, fps, frames_out)[0]

    # ---- direct mapping ----
    t0 = time.time()
    f_tr = np.asarray(cb.compute_features(tr_wav, model.fps)["normalized"])
    y_tr, _ = cb.pose_vectors(cb.resample(cb.read_bvh(tr_bvh), model.fps), joints)
    n = min(len(f_tr), len(y_tr))
    dm = B.DirectMapping().fit([f_tr[:n]], [np.asarray(y_tr)[:n]])
    f_te = np.asarray(cb.compute_features(te_wav, model.fps)["normalized"])
    dm_motion15 = cb.motion_from_pose_vectors(model.skeleton, dm.predict(f_te), joints, model.fps)
    motions["direct mapping"] = cb.resample(dm_motion15, fps)
    timings["direct_mapping_s"] = time.time() - t0
    motions["ground truth"] = gt_motion
    gt_labels = np.asarray(cb.annotate(cb.resample(gt_motion, model.fps))["labels"])

    # ---- the pipeline driven by the held-out take's own annotation (no speech model) ----
    true_labels = np.zeros(len(labels), dtype=np.int32)  # the CRF track's length: the speech's, at the model rate
    n_true = min(len(labels), len(gt_labels))
    true_labels[:n_true] = gt_labels[:n_true]
    true_labels[n_true:] = gt_labels[n_true - 1]
    syn_t = B.synthesize(cb, parts, true_labels, seed=args.seed)
    mask_t = B.transition_windows(syn_t, model.fps, fps, frames_out)[0]
    for name, decoding in (("true labels", None), ("true labels, GP-mean decoding", "gp-mean")):
        motions[name] = cb.motion_from_pose_vectors(model.skeleton, B.decode(cb, parts, syn_t, fps, frames_out, decoding),
                                                    joints, fps)
        masks[name] = mask_t

    # ---- metrics ----
    T = min(frames_out, gt_motion.frames, *(m.frames for m in motions.values()))
    P = {k: eval_positions(cb, m)[:T] for k, m in motions.items()}
    P_train = eval_positions(cb, train_motion)
    onsets = audio_onsets(te_wav)
    onsets = onsets[onsets < T / fps]
    # smoothness reference: the held-out capture on its glitch-free frames (EVAL_JOINTS: the wrists come first)
    real_smooth = M.smoothness(P["ground truth"], fps)
    source_smooth = M.smoothness(P_train, fps)  # the capture the pipeline's pieces come from (the training take)
    order = max(1, int(round(BEAT_ORDER_S * fps)))
    beat_speed_scale = M.central_speed(P_train, fps).mean(axis=0)  # [J], EMAGE's avg_vel of the training data
    # reference for the jerk column: the training take itself through the paper's representation (its latent
    # points, cubic 15 -> 30 fps resampling, GP mean), vs the training mocap at 30 fps
    X = parts.latent
    Y_rec = B.decode_gp_mean(cb, parts, X, model.fps, fps, int(round(len(X) * fps / model.fps)))
    P_rec = eval_positions(cb, cb.motion_from_pose_vectors(model.skeleton, Y_rec, joints, fps))
    n_rec = min(len(P_rec), len(P_train))
    reconstruction = {"jerk": float(M.mean_jerk(P_rec[:n_rec], fps).mean()),
                      "jerk_training_mocap": float(M.mean_jerk(P_train[:n_rec], fps).mean()),
                      "mean_speed": float(M.mean_speed(P_rec[:n_rec], fps).mean()),
                      "mean_speed_training_mocap": float(M.mean_speed(P_train[:n_rec], fps).mean())}
    # control for beat alignment: the ground truth against its own onsets shifted in time (circularly), i.e.
    # the same motion and onset statistics without the synchrony
    shifts = (5.0, 10.0, 20.0, 40.0)
    ba_shifted = [M.beat_alignment_motion(np.sort((onsets + sh) % (T / fps)), P["ground truth"], fps, BEAT_SIGMA, order,
                                          BEAT_MIN_RELATIVE_SPEED, beat_speed_scale) for sh in shifts]
    crf_agree = M.label_agreement(gt_labels, labels)
    rows = {}
    for name in SYSTEMS:
        p = P[name]
        ann = np.asarray(cb.annotate(cb.resample(motions[name], model.fps))["labels"])
        agree = M.label_agreement(gt_labels, ann)
        r = {
            "jerk": float(M.mean_jerk(p, fps).mean()),
            # at the model rate (every other frame): free of the 15 -> 30 fps upsampling's own jerk
            "jerk_model_rate": float(M.mean_jerk(p[::2], fps / 2).mean()),
            "acceleration": float(M.mean_acceleration(p, fps).mean()),
            "hellinger": float(M.speed_hellinger(p, P["ground truth"], fps, SPEED_BIN, SPEED_MAX).mean()),
            "beat_alignment": M.beat_alignment_motion(onsets, p, fps, BEAT_SIGMA, order, BEAT_MIN_RELATIVE_SPEED,
                                                      beat_speed_scale),
            "label_kappa": agree["kappa"],
            # the label track the system was driven by (the CRF's), vs the held-out annotation
            "input_kappa": (1.0 if name.startswith("true labels") or name == "ground truth" else
                            crf_agree["kappa"] if name in masks else float("nan")),
            "label_accuracy": agree["accuracy"],
            "gesture_rate": agree["positive_rate_pred"],
            "mean_speed": float(M.mean_speed(p, fps).mean()),
            "pose_variance": float(M.pose_variance(p).mean()),
            "nn_distance": M.transition_naturalness(p, P_train, fps, TAU),
            "nn_distance_transitions": (M.transition_naturalness(p, P_train, fps, TAU, masks[name][:T])
                                        if name in masks else float("nan")),
        }
        sm = M.smoothness(p, fps)
        for key in ("jerk", "acceleration", "wrist_speed", "band_power"):
            r[key + "_ratio"] = sm[key] / real_smooth[key]
        r["glitch_free_share"] = sm["valid_share"]
        r["jerk_source_ratio"] = sm["jerk"] / source_smooth["jerk"]
        if name in masks:  # where the jerk comes from: inside the transition windows vs the copied segments
            jn = M.derivative_norms(p, fps, 3).mean(axis=1)  # [T-3], sample k spans frames k..k+3
            inside = masks[name][:T][1:len(jn) + 1]
            r["jerk_in_transitions"] = float(jn[inside].mean()) if inside.any() else float("nan")
            r["jerk_outside_transitions"] = float(jn[~inside].mean())
        rows[name] = r
    info = {
        "train": train, "test": test, "frames": T, "fps": fps, "onsets": int(len(onsets)),
        "transitions": len(windows), "transition_records": len(syn["transitions"]),
        "transition_frames": int(mask[:T].sum()),
        "transitions_random": len(syn_r["transitions"]),
        "dropped_pieces": int(sum(1 for c in syn["chosen_segments"] if c < 0)),
        "crf_vs_annotation": crf_agree, "reconstruction": reconstruction, "real_smoothness": real_smooth,
        "training_take_smoothness": source_smooth,
        "beat_alignment_gt_shifted_onsets": dict(zip(map(str, shifts), ba_shifted)), "replay_error": replay_error, "decode_error": decode_error,
        "ridge_alpha": dm.alpha, "ridge_smoothing_frames": dm.sigma, "timings": timings, "provenance": json.loads(model.provenance_json).get("timings", {}),
    }
    # ---- transitions on real gaps of the held-out take (scripts/eval/gaps.py) ----
    t0 = time.time()

    def gap_positions(Y):
        return eval_positions(cb, cb.motion_from_pose_vectors(model.skeleton, np.ascontiguousarray(Y), joints, model.fps))

    info["gaps"] = G.gap_test(cb, cb.resample(cb.read_bvh(te_bvh), model.fps), joints, gap_positions,
                              training.gpdm_config(cb, args.inducing, args.iterations),
                              seed=args.seed, log=lambda s: log(f"[{train}->{test}] {s}"))
    timings["gap_test_s"] = time.time() - t0
    plots = make_plots(cb, args.out, train, test, P, fps, gt_labels, labels, motions, model, syn, windows)
    return rows, info, plots


def make_plots(cb, out, train, test, P, fps, gt_labels, crf_labels, motions, model, syn, windows):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    tag = f"{train}_to_{test}"
    files = {}
    colours = {"ground truth": "k", "full pipeline": "C0", "GP-mean decoding": "C4", "random selection": "C2",
               "linear blend": "C1", "direct mapping": "C3"}  # the systems plotted
    # wrist height
    fig, axes = plt.subplots(2, 1, figsize=(12, 6), sharex=True)
    span = slice(0, int(30 * fps))
    for ax, j, title in ((axes[0], 0, "right wrist"), (axes[1], 1, "left wrist")):
        for name in colours:
            y = P[name][span, j, 1]
            ax.plot(np.arange(len(y)) / fps, y, colours[name], lw=1.6 if name == "ground truth" else 1.0, label=name)
        for a, b in windows:
            if a / fps < 30:
                ax.axvspan(a / fps, b / fps, color="C0", alpha=0.08)
        ax.set_ylabel(f"{title} height (cm)")
    axes[0].legend(ncol=5, fontsize=8, loc="upper right")
    axes[1].set_xlabel(f"time (s), test take {test}; shaded: GP transition windows of the full pipeline")
    fig.tight_layout()
    files["wrist height"] = f"wrist_height_{tag}.png"
    fig.savefig(os.path.join(out, files["wrist height"]), dpi=90)
    plt.close(fig)
    # speed histograms
    fig, axes = plt.subplots(1, 2, figsize=(12, 4))
    edges = np.arange(0, 200 + SPEED_BIN, SPEED_BIN)
    for ax, j, title in ((axes[0], 0, "right wrist"), (axes[1], 1, "left wrist")):
        for name in colours:
            s = M.joint_speed(P[name], fps)[:, j]
            ax.plot(edges[:-1] + SPEED_BIN / 2, M.histogram(s, edges), colours[name], label=name,
                    lw=1.6 if name == "ground truth" else 1.0)
        ax.set_xlabel(f"{title} speed (cm/s)")
        ax.set_ylabel("fraction of frames")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    files["speed histograms"] = f"speed_hist_{tag}.png"
    fig.savefig(os.path.join(out, files["speed histograms"]), dpi=90)
    plt.close(fig)
    # label tracks
    tracks = [("GT annotation", gt_labels), ("CRF (full pipeline input)", crf_labels)]
    for name in SYSTEMS[1:]:
        tracks.append((f"annotation of {name}", np.asarray(cb.annotate(cb.resample(motions[name], model.fps))["labels"])))
    fig, ax = plt.subplots(figsize=(12, 3))
    for i, (name, lab) in enumerate(tracks):
        t = np.arange(len(lab)) / model.fps
        ax.fill_between(t, -i - 0.4, -i + 0.4, where=np.asarray(lab) == 1, step="post", color="C0" if i == 1 else "0.3")
    ax.set_yticks([-i for i in range(len(tracks))])
    ax.set_yticklabels([n for n, _ in tracks], fontsize=8)
    ax.set_xlabel("time (s); filled = gesture")
    fig.tight_layout()
    files["label tracks"] = f"labels_{tag}.png"
    fig.savefig(os.path.join(out, files["label tracks"]), dpi=90)
    plt.close(fig)
    # latent manifold (PCA of the training latent points), generated path on top
    X = np.asarray(model.latent)
    mu = X.mean(axis=0)
    _, _, Vt = np.linalg.svd(X - mu, full_matrices=False)
    Z = (X - mu) @ Vt[:2].T
    G = (np.asarray(syn["latent"]) - mu) @ Vt[:2].T
    fl = np.asarray(model.frame_labels)
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.scatter(Z[fl == 0, 0], Z[fl == 0, 1], s=4, c="0.6", label="training, non-gesture")
    ax.scatter(Z[fl == 1, 0], Z[fl == 1, 1], s=4, c="C1", label="training, gesture")
    ax.plot(G[:300, 0], G[:300, 1], "C0", lw=0.8, label="generated path (first 20 s)")
    ax.set_xlabel("latent PC 1")
    ax.set_ylabel("latent PC 2")
    ax.legend(fontsize=8)
    ax.set_title(f"GPDM latent space (Q = {X.shape[1]}), trained on {train}")
    fig.tight_layout()
    files["latent manifold"] = f"latent_{tag}.png"
    fig.savefig(os.path.join(out, files["latent manifold"]), dpi=90)
    plt.close(fig)
    return files


COLUMNS = [  # key, header, format
    ("jerk_ratio", "jerk / real", "{:.2f}"),
    ("acceleration_ratio", "accel. / real", "{:.2f}"),
    ("wrist_speed_ratio", "wrist speed / real", "{:.2f}"),
    ("band_power_ratio", "4–15 Hz / real", "{:.2f}"),
    ("jerk_source_ratio", "jerk / training take", "{:.2f}"),
    ("jerk", "jerk (cm/s³)", "{:.0f}"),
    ("jerk_model_rate", "jerk @15 fps", "{:.0f}"),
    ("acceleration", "accel. (cm/s²)", "{:.0f}"),
    ("hellinger", "Hellinger speed ↓", "{:.3f}"),
    ("beat_alignment", "beat align.", "{:.3f}"),
    ("input_kappa", "CRF track κ", "{:.3f}"),
    ("label_kappa", "output label κ", "{:.3f}"),
    ("gesture_rate", "gesture rate", "{:.2f}"),
    ("mean_speed", "mean speed (cm/s)", "{:.1f}"),
    ("pose_variance", "pose var. (cm²)", "{:.1f}"),
    ("nn_distance", "NN dist. all (cm)", "{:.2f}"),
    ("nn_distance_transitions", "NN dist. transitions (cm)", "{:.2f}"),
]


def table_rows(results):
    """[(direction, system, [cells])] for every direction and system."""
    out = []
    for direction, (rows, info, _) in results.items():
        for name in SYSTEMS:
            cells = []
            for key, _, fmt in COLUMNS:
                v = rows[name][key]
                cells.append("–" if v != v else fmt.format(v))
            out.append((direction, name, cells))
    return out


def write_report(out, results, settings):
    md = ["# Coverbal objective evaluation", "",
          f"Settings: {settings}. Metrics on world positions of {', '.join(EVAL_JOINTS)} (cm), means over those "
          "joints; see docs/evaluation.md for definitions.", "",
          "| train → test | system | " + " | ".join(h for _, h, _ in COLUMNS) + " |",
          "|---|---|" + "---|" * len(COLUMNS)]
    for direction, name, cells in table_rows(results):
        md.append(f"| {direction} | {name} | " + " | ".join(cells) + " |")
    md.append("")
    md += ["## Transitions on real gaps", "",
           f"Gaps cut out of the held-out take ({G.GAPS_PER_LENGTH} per length, seeded), a motion model trained on the "
           "rest for each length, two real frames known on each side, filled by each method (scripts/eval/gaps.py); "
           "positions of the evaluation joints at the model rate; mean ± 95 % interval over the gaps.", ""]
    md += G.gap_table({d: info["gaps"] for d, (_, info, _) in results.items()})
    md.append("")
    for direction, (rows, info, plots) in results.items():
        c = info["crf_vs_annotation"]
        md += [f"## {direction}", "",
               f"CRF label track vs the annotation of the held-out take: accuracy {c['accuracy']:.3f}, kappa "
               f"{c['kappa']:.3f}, gesture F1 {c['f1']:.3f} (gesture rate {c['positive_rate_pred']:.2f} predicted, "
               f"{c['positive_rate_ref']:.2f} annotated). Transitions: {info['transitions']} "
               f"({info['transition_frames']} of {info['frames']} output frames), dropped pieces "
               f"{info['dropped_pieces']}; {info['onsets']} audio onsets; ridge alpha {info['ridge_alpha']:g}, "
               f"smoothing sigma {info['ridge_smoothing_frames']:g} frames at 15 fps; "
               f"timings {json.dumps({k: round(v, 1) for k, v in info['timings'].items()})}.", ""]
        rc = info["reconstruction"]
        md.append(f"Reference for jerk: the training take decoded from its own latent points through the same 15 → "
                  f"{info['fps']:g} fps resampling and GP mean has jerk {rc['jerk']:.0f} vs {rc['jerk_training_mocap']:.0f} "
                  f"for its mocap (mean speed {rc['mean_speed']:.1f} vs {rc['mean_speed_training_mocap']:.1f} cm/s): "
                  "that much excess jerk comes from the model rate, not from synthesis.")
        md.append("")
        rs = info["real_smoothness"]
        md.append(f"Smoothness ratios are to the held-out capture on its glitch-free frames ({100 * rs['valid_share']:.1f} % "
                  f"of them; a glitch: any joint faster than {M.GLITCH_SPEED_CM_S:.0f} cm/s for one frame, "
                  f"±{M.GLITCH_PAD_S:g} s left out): jerk {rs['jerk']:.0f} cm/s³, acceleration {rs['acceleration']:.0f} "
                  f"cm/s², wrist speed {rs['wrist_speed']:.1f} cm/s, {M.TREMOR_BAND_HZ[0]:g}–{M.TREMOR_BAND_HZ[1]:g} Hz "
                  f"wrist-velocity power {rs['band_power']:.0f} (cm/s)² per window. Each system is measured on its own "
                  "glitch-free frames by the same rule (share: " + ", ".join(
                      f"{n} {100 * rows[n]['glitch_free_share']:.1f} %" for n in SYSTEMS) + ").")
        md.append("")
        sh = info["beat_alignment_gt_shifted_onsets"]
        md.append(f"Beat-alignment control: the ground truth against its own onsets shifted by "
                  + ", ".join(f"{k} s" for k in sh) + " scores " + ", ".join(f"{v:.3f}" for v in sh.values())
                  + f" (mean {np.mean(list(sh.values())):.3f}) against {rows['ground truth']['beat_alignment']:.3f} aligned.")
        md.append("")
        md.append("Jerk (cm/s³) inside the GP / blended transition windows vs elsewhere: " + "; ".join(
            f"{n} {rows[n]['jerk_in_transitions']:.0f} vs {rows[n]['jerk_outside_transitions']:.0f}"
            for n in SYSTEMS if "jerk_in_transitions" in rows[n]) + ".")
        md.append("")
        for title, f in plots.items():
            md += [f"### {title}", "", f"![{title}]({f})", ""]
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("\n".join(md))
    h = ["<!DOCTYPE html><html><head><meta charset='utf-8'><title>Coverbal evaluation</title>",
         "<style>body{font-family:sans-serif;max-width:1300px;margin:auto}table{border-collapse:collapse;font-size:13px}"
         "td,th{border:1px solid #999;padding:3px 6px;text-align:right}td:nth-child(-n+2){text-align:left}</style>",
         "</head><body><h1>Coverbal objective evaluation</h1>", f"<p>{html.escape(settings)}</p><table><tr><th>train → test</th>"
         "<th>system</th>" + "".join(f"<th>{html.escape(hd)}</th>" for _, hd, _ in COLUMNS) + "</tr>"]
    for direction, name, cells in table_rows(results):
        h.append(f"<tr><td>{direction}</td><td>{name}</td>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    h.append("</table>")
    for direction, (rows, info, plots) in results.items():
        h.append(f"<h2>{html.escape(direction)}</h2>")
        for title, f in plots.items():
            h.append(f"<h3>{html.escape(title)}</h3><img src='{f}' style='max-width:100%'>")
    h.append("</body></html>")
    with open(os.path.join(out, "report.html"), "w") as f:
        f.write("\n".join(h))
    with open(os.path.join(out, "metrics.json"), "w") as f:
        json.dump({d: {"metrics": r, "info": i, "plots": p} for d, (r, i, p) in results.items()}, f, indent=1)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=repo.shared_data("zeggs"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "eval"))
    ap.add_argument("--pairs", default="001_Neutral_0:003_Neutral_2,003_Neutral_2:001_Neutral_0",
                    help="train:test take pairs, comma separated")
    training.add_arguments(ap)
    ap.add_argument("--fps", type=float, default=30.0, help="output / evaluation frame rate")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--reuse-models", action="store_true", help="load out/eval/model_<train>.cvb if it exists")
    ap.add_argument("--early-stopping", type=int, default=0,
                    help="GPDM held-out early stopping on up to N poses between training frames (0 = off)")
    args = ap.parse_args()
    pairs = [p.split(":") for p in args.pairs.split(",")]
    for a, b in pairs:
        for f in (a + ".bvh", a + ".wav", b + ".bvh", b + ".wav"):
            if not os.path.exists(os.path.join(args.data, f)):
                print(f"evaluate: skipped, shared data not found: {os.path.join(args.data, f)}", file=sys.stderr)
                return 0
    missing = [m for m in ("matplotlib", "scipy") if importlib.util.find_spec(m) is None]
    if missing:  # before minutes of work, not at the first plot
        print(f"evaluate: {sys.executable} has no {' or '.join(missing)} (the report's plots and intervals need them): "
              "run it with a Python that has them, e.g. Debian's /usr/bin/python3 or scripts/tools_venv.sh's",
              file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    cb = repo.load_native()
    t_start = time.time()

    def log(s):
        print(f"[{time.time() - t_start:6.1f} s] {s}", flush=True)

    results = {}
    for train, test in pairs:
        rows, info, plots = run_direction(cb, args, train, test, log)
        results[f"{train[:3]} → {test[:3]}"] = (rows, info, plots)
        log(f"[{train}->{test}] done: {json.dumps({k: round(v, 1) for k, v in info['timings'].items()})}")
    try:
        import subprocess
        head = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], stdout=subprocess.PIPE,
                              text=True).stdout.strip()
    except OSError:
        head = "?"
    module_time = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(os.path.getmtime(cb.__file__)))
    settings = (f"git {head}, module built {module_time}; GPDM Q = 9 at 15 fps, sparse M = {args.inducing}, {args.iterations} L-BFGS iterations"
                + (f" (early stopping on {args.early_stopping} held-out poses)" if args.early_stopping else "")
                + ", CRF defaults, "
                f"seed {args.seed}, evaluated at {args.fps:g} fps; total {time.time() - t_start:.0f} s"
                + (" (models reused from a previous run)" if args.reuse_models else ""))
    write_report(args.out, results, settings)
    for direction, name, cells in table_rows(results):
        print(f"{direction:10s} {name:17s} " + " ".join(f"{c:>9s}" for c in cells))
    log(f"report: {os.path.join(args.out, 'report.md')} and report.html")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Transitions by GP interpolation in latent space vs a linear blend of poses (Chiu & Marsella 2014, sec. 3.1/3.3).

On real takes: a latent motion model is fitted to one take (training), the other take's own gesture label track
drives synthesize(), and every accepted transition is compared with the conventional alternative over exactly the
same frames: a linear blend, in the original pose space, from the pose at path[1] to the pose at path[M-2].

Reported, at the model rate (15 fps), in pose-vector space (exponential maps, radians):
  * acceleration |y[t+1] - 2 y[t] + y[t-1]| fps^2 and jerk |y[t+2] - 3 y[t+1] + 3 y[t] - y[t-1]| fps^3 over the
    transition frames (the two known points on each side included, so kinks where a blend starts and stops count),
    as medians / 95th percentiles and as percentile ranks within the ground-truth mocap's own distribution;
  * the distance from each generated transition pose to the nearest real training pose, next to the same distance
    for the real frames of the held-out take (what "a plausible new pose" looks like).
A plot shows one transition (a joint angle over time) for both methods.

Latent model. --latent gpdm uses the project's GPDM (train_gpdm, sparse, and train_latent_predictor for f and
g). The default --latent pca is a quick stand-in that needs no training run: PCA of the training pose vectors
(Q dimensions, decoded linearly) with second-order GP-mean dynamics x_t = b + k([a, b], U) W fitted here (RBF +
white noise, hyperparameters by scikit-learn's marginal likelihood on a subsample), forward on (x[t-2], x[t-1])
and backward on (x[t+2], x[t+1]). It tests the transition algorithm and the pose-space comparison, not the GPDM's
own latent space.

Usage: python3 scripts/compare_transitions.py [--build BUILD] [--plot out/transition.png]
ZEGGS data is CC BY-NC-ND: this script reads it from ../shared/data and writes only statistics and a plot.
"""
import argparse
import os
import time

import warnings

import numpy as np
from scipy.stats import ks_2samp

import repo
from eval import metrics as M


class PcaLatent:
    """X = (Y - mean) V_Q / s, decode X -> mean + s X V_Q^T; s makes column 0 unit variance."""

    def __init__(self, Y, q):
        self.mean = Y.mean(axis=0)
        _, sv, vt = np.linalg.svd(Y - self.mean, full_matrices=False)
        self.components = vt[:q]  # [Q][D]
        self.scale = sv[0] / np.sqrt(len(Y))
        self.explained = float((sv[:q] ** 2).sum() / (sv ** 2).sum())

    def encode(self, Y):
        return (Y - self.mean) @ self.components.T / self.scale

    def decode(self, X):
        return self.mean + self.scale * X @ self.components


class GpStepPredictor:
    """Second-order GP-mean predictor: x_t = b + k(u, U) W, u = [a, b], W = (K + s2 I)^-1 (X_t - B)."""

    def __init__(self, A, B, T, rng, fit_samples=500):
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

        U = np.hstack([A, B])
        steps = T - B
        pick = rng.choice(len(U), size=min(fit_samples, len(U)), replace=False)
        kernel = ConstantKernel(1.0) * RBF(length_scale=np.median(np.abs(U)) + 1e-3) + WhiteKernel(1e-4, noise_level_bounds=(1e-9, 1e-1))
        gpr = GaussianProcessRegressor(kernel=kernel, normalize_y=False, random_state=0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # bound warnings from the optimiser; the fitted values are printed
            gpr.fit(U[pick], steps[pick])
        k = gpr.kernel_
        self.amplitude = k.k1.k1.constant_value
        self.length_scale = float(k.k1.k2.length_scale)
        self.noise = k.k2.noise_level
        self.U = U
        K = self._k(U, U) + self.noise * np.eye(len(U))
        self.W = np.linalg.solve(K, steps)

    def _k(self, P, R):
        d2 = (P ** 2).sum(1)[:, None] + (R ** 2).sum(1)[None, :] - 2 * P @ R.T
        return self.amplitude * np.exp(-0.5 * np.maximum(d2, 0) / self.length_scale ** 2)

    def __call__(self, a, b):
        u = np.concatenate([a, b])[None, :]
        return b + (self._k(u, self.U) @ self.W)[0]


class GpdmLatent:
    """The project's GPDM: decode = GP mean of the latent -> pose mapping, encode = maximum-likelihood projection."""

    def __init__(self, model):
        self.model = model

    def encode(self, Y):
        return np.asarray(self.model.project_all(Y, 30))

    def decode(self, X):
        return np.asarray(self.model.predict_mean(np.asarray(X)))


def triples(X, direction):
    """(a, b, x_t) for all t of one sequence: forward a=x[t-2], b=x[t-1]; backward a=x[t+2], b=x[t+1]."""
    if direction == "forward":
        return X[:-2], X[1:-1], X[2:]
    return X[2:], X[1:-1], X[:-2]


def acceleration(Y, fps):
    return M.path_derivative_norms(Y, fps, 2)  # entry i at frame i + 1


def jerk(Y, fps):
    return M.path_derivative_norms(Y, fps, 3)  # entry i spans frames i .. i + 3


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", help="CMake build folder holding native/_coverbal*.so (default: see scripts/repo.py)")
    ap.add_argument("--data", default=repo.shared_data())
    ap.add_argument("--train", default="zeggs/001_Neutral_0.bvh", help="take the model and segments come from")
    ap.add_argument("--test", default="zeggs/003_Neutral_2.bvh", help="take whose labels drive synthesis (ground truth)")
    ap.add_argument("--fps", type=float, default=15.0, help="model frame rate")
    ap.add_argument("--latent", choices=("pca", "gpdm"), default="pca",
                    help="pca: PCA + GP dynamics fitted here (stand-in); gpdm: the project's train_gpdm + "
                         "train_latent_predictor (needs the gp bindings)")
    ap.add_argument("--latent-dim", type=int, default=9)
    ap.add_argument("--inducing", type=int, default=150, help="gpdm: inducing points (sparse DTC model)")
    ap.add_argument("--iterations", type=int, default=100, help="gpdm: L-BFGS iterations")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quantile", type=float, default=None,
                    help="transition_threshold_quantile (default: SynthesisConfig's)")
    ap.add_argument("--plot", default=os.path.join(repo.ROOT, "out", "compare_transitions.png"))
    ap.add_argument("--joint", default="RightArm", help="joint whose angle is plotted")
    args = ap.parse_args()

    c = repo.load_native(args.build)
    rng = np.random.default_rng(args.seed)
    t0 = time.time()
    takes = {}
    for role, rel in (("train", args.train), ("test", args.test)):
        motion = c.resample(c.read_bvh(os.path.join(args.data, rel)), args.fps)
        Y, joint_names = c.pose_vectors(motion)
        labels = np.asarray(c.annotate(motion)["labels"], dtype=int)
        takes[role] = (np.asarray(Y), labels, joint_names, motion)
    Ytr, labels_tr, joint_names, _ = takes["train"]
    Yte, labels_te, _, motion_te = takes["test"]
    fps = args.fps

    segments = c.build_segment_table(labels_tr.tolist(), [0] * len(labels_tr))
    print(f"training take {args.train}: {len(Ytr)} frames at {fps:g} fps, {len(segments)} segments, "
          f"pose dim {Ytr.shape[1]}")
    if args.latent == "pca":
        latent = PcaLatent(Ytr, args.latent_dim)
        X = latent.encode(Ytr)
        fwd_gp = GpStepPredictor(*triples(X, "forward"), rng)
        bwd_gp = GpStepPredictor(*triples(X, "backward"), rng)
        fwd, bwd = fwd_gp, bwd_gp
        print(f"latent: PCA stand-in, Q={args.latent_dim}, explains {100 * latent.explained:.1f} % of variance; "
              f"GP dynamics length scale forward {fwd_gp.length_scale:.3f}, backward {bwd_gp.length_scale:.3f}")
    else:
        t1 = time.time()
        model, report = c.train_gpdm(Ytr, [len(Ytr)], latent_dim=args.latent_dim, inducing_points=args.inducing,
                                     lbfgs=c.LbfgsParams(max_iterations=args.iterations))
        latent = GpdmLatent(model)
        X = np.asarray(model.X)
        fwd_p = c.train_latent_predictor(X, [len(X)], backward=False)
        bwd_p = c.train_latent_predictor(X, [len(X)], backward=True)
        fwd, bwd = fwd_p, bwd_p
        print(f"latent: GPDM Q={args.latent_dim}, {args.inducing} inducing points, {report['iterations']} iterations "
              f"({report['stop_reason']}), {time.time() - t1:.0f} s with the two latent predictors")
    quantile = args.quantile if args.quantile is not None else c.SynthesisConfig().transition_threshold_quantile
    stats = c.latent_step_statistics(X, segments, quantile)
    print(f"latent steps inside segments: mean square {stats['mean_square_step']:.4f}, {100 * quantile:g}th percentile "
          f"{stats['quantile_square_step']:.4f} (the transition threshold)")

    gt_acc, gt_jerk = acceleration(Yte, fps), jerk(Yte, fps)

    # Wrist positions (cm) by forward kinematics of pose vectors, the same way for every row (root translation and
    # heading from the test take's first frame), so only the poses differ.
    wrist_names = [n for n in ("LeftHand", "RightHand") if n in motion_te.joint_names]

    def wrists(Y):
        mo = c.motion_from_pose_vectors(motion_te, np.ascontiguousarray(Y), joint_names, fps)
        P = np.asarray(c.world_positions(mo))
        idx = [mo.joint_names.index(n) for n in wrist_names]
        return P[:, idx, :].reshape(len(P), -1)  # [F][3 * wrists]

    Wte = wrists(Yte)
    gt_wacc, gt_wjerk = acceleration(Wte, fps), jerk(Wte, fps)
    gt_recon = latent.decode(latent.encode(Yte))
    nd_real = M.nearest_distances(Yte, Ytr)
    nd_recon = M.nearest_distances(gt_recon, Ytr)
    print("\nacceleration in rad/s^2, jerk in rad/s^3 (pose-vector norm at 15 fps). pct: percentile rank of the median"
          " within the ground-truth mocap's distribution (50 = typical). KS: Kolmogorov-Smirnov distance to that"
          " distribution (0 = same). join: at the known points next to the generated frames (where a blend starts/stops)."
          " nearest: distance (rad) of generated poses to the nearest training pose.")

    plotted = None
    for title, distance_weight in (("selection as configured (close starts preferred)", None),
                                   ("harder joins: latent distance ignored in selection", 0.0)):
        config = c.SynthesisConfig(seed=args.seed)
        if args.quantile is not None:
            config.transition_threshold_quantile = args.quantile
        if distance_weight is not None:
            config.distance_weight = distance_weight
        t1 = time.time()
        result = c.synthesize(labels_te.tolist(), X, segments, fwd, bwd, config)
        Z = np.asarray(result["latent"])
        Ygp = latent.decode(Z)
        trans = result["transitions"]
        accepted = [t for t in trans if t["accepted"] and t["length"] >= 5]
        print(f"\n== {title}")
        print(f"synthesis for {args.test}'s {len(labels_te)}-frame label track: {len(result['pieces'])} pieces, "
              f"{len(trans)} joins, {len(accepted)} accepted transitions (M: median "
              f"{np.median([t['length'] for t in accepted]):.0f}, max {max(t['length'] for t in accepted)}), "
              f"{sum(not t['accepted'] for t in trans)} fallbacks ({sum(t['tries'] == 0 for t in trans)} with no room "
              f"for a transition, {sum(t['tries'] > 0 and not t['accepted'] for t in trans)} over the threshold at "
              f"every length that fit, up to M={config.transition_max_length}); {time.time() - t1:.1f} s")

        # Linear blend in pose space over exactly the same frames, between the same boundary poses.
        Ylin = Ygp.copy()
        window, joins = set(), set()
        for t in accepted:
            s, m = t["output_start"], t["length"]
            p1, p2 = Ygp[s + 1], Ygp[s + m - 2]
            for k in range(2, m - 2):
                w = (k - 1) / (m - 3)
                Ylin[s + k] = (1 - w) * p1 + w * p2
                window.add(s + k)
            joins.update((s + 1, s + m - 2))
        window = np.array(sorted(window))
        joins = np.array(sorted(joins))
        evaluated = np.array(sorted(set(window) | set(joins)))
        print(f"{len(window)} generated frames; acc/jerk over them and their {len(joins)} join frames")
        head = (f"{'method':32s} {'acc med':>8s} {'p95':>7s} {'pct':>4s} {'KS':>5s} {'join':>7s} {'jerk med':>9s}"
                f" {'p95':>8s} {'pct':>4s} {'KS':>5s} {'join':>8s} {'nearest':>8s} {'p95':>6s}")
        print(head)
        print("-" * len(head))

        def row(name, acc_all, jerk_all, frames, join_frames, nd, ref=(gt_acc, gt_jerk)):
            # acc_all[i] is at frame i+1; jerk_all[i] spans frames i..i+3, attributed to frame i+1.
            a = acc_all[np.clip(frames - 1, 0, len(acc_all) - 1)]
            j = jerk_all[np.clip(frames - 1, 0, len(jerk_all) - 1)]
            aj = acc_all[np.clip(join_frames - 1, 0, len(acc_all) - 1)] if join_frames is not None else a
            jj = jerk_all[np.clip(join_frames - 1, 0, len(jerk_all) - 1)] if join_frames is not None else j
            ks_a = ks_2samp(a, ref[0]).statistic
            ks_j = ks_2samp(j, ref[1]).statistic
            near = f" {np.median(nd):8.3f} {np.percentile(nd, 95):6.3f}" if nd is not None else ""
            print(f"{name:32s} {np.median(a):8.1f} {np.percentile(a, 95):7.1f} {M.percentile_rank(np.median(a), ref[0]):4.0f}"
                  f" {ks_a:5.2f} {np.median(aj):7.1f} {np.median(j):9.0f} {np.percentile(j, 95):8.0f}"
                  f" {M.percentile_rank(np.median(j), ref[1]):4.0f} {ks_j:5.2f} {np.median(jj):8.0f}" + near)

        for name, Y in (("GP interpolation (latent)", Ygp), ("linear blend (pose space)", Ylin)):
            row(name, acceleration(Y, fps), jerk(Y, fps), evaluated, joins, M.nearest_distances(Y[window], Ytr))
        all_frames = np.arange(1, len(Yte) - 2)
        row("ground-truth mocap (all frames)", gt_acc, gt_jerk, all_frames, None, nd_real)
        row("ground truth, encoded+decoded", acceleration(gt_recon, fps), jerk(gt_recon, fps), all_frames, None,
            nd_recon)
        print(f"wrists ({' + '.join(wrist_names)}), world positions: acceleration cm/s^2, jerk cm/s^3")
        print(head[:head.index(" nearest")])
        for name, Y in (("GP interpolation (latent)", Ygp), ("linear blend (pose space)", Ylin)):
            W = wrists(Y)
            row(name, acceleration(W, fps), jerk(W, fps), evaluated, joins, None, (gt_wacc, gt_wjerk))
        row("ground-truth mocap (all frames)", gt_wacc, gt_wjerk, all_frames, None, None, (gt_wacc, gt_wjerk))
        if plotted is None:
            plotted = (Ygp, Ylin, accepted)

    # Plot one transition: the longest accepted one, the largest-variance angle of --joint.
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        Ygp, Ylin, accepted = plotted

        def isolated(r):  # no other transition within 8 frames, so the plot shows this one alone
            return all(o is r or o["output_start"] > r["output_start"] + r["length"] + 8 or
                       o["output_start"] + o["length"] + 8 < r["output_start"] for o in accepted)

        t = max([r for r in accepted if isolated(r)] or accepted, key=lambda r: r["length"])
        s, m = t["output_start"], t["length"]
        j = joint_names.index(args.joint) if args.joint in joint_names else 0
        dims = range(3 * j, 3 * j + 3)
        d = max(dims, key=lambda k: Ytr[:, k].var())
        lo, hi = max(0, s - 8), min(len(Ygp), s + m + 8)
        frames = np.arange(lo, hi)
        os.makedirs(os.path.dirname(os.path.abspath(args.plot)), exist_ok=True)
        fig, ax = plt.subplots(figsize=(8, 4))
        ax.axvspan((s + 1.5) / fps, (s + m - 2.5) / fps, color="0.9", label="generated frames")
        ax.axvspan((s - 0.5) / fps, (s + 1.5) / fps, color="0.75", label="known points")
        ax.axvspan((s + m - 2.5) / fps, (s + m - 0.5) / fps, color="0.75")
        ax.plot(frames / fps, np.degrees(Ylin[lo:hi, d]), "o-", ms=3, label="linear blend in pose space")
        ax.plot(frames / fps, np.degrees(Ygp[lo:hi, d]), "o-", ms=3, label="GP interpolation in latent space")
        ax.set_xlim(lo / fps, (hi - 1) / fps)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"{joint_names[j]} exp-map component {d - 3 * j} (deg)")
        ax.set_title(f"Transition of M={m} frames at {s / fps:.2f} s ({os.path.basename(args.test)} labels)")
        ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
        print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()

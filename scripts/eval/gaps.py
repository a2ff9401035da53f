# SPDX-License-Identifier: GPL-3.0-or-later
"""The gap test: how well does each way of making a transition fill a real gap?

For each gap length, GAPS_PER_LENGTH gaps are cut out of a take at the model rate (one per equal stretch of the
take, placed with a fixed seed) and a motion model is trained on what is left (each stretch between gaps a
sequence of its own): the gaps' frames are motion the model never saw, and the frames at their ends are training
frames with latent points, just as the ends of a synthesis transition are (synth/transition.h). The two real frames
on each side are the known points, and every method fills the gap:

- pipeline: the paper's GP interpolation (forward f + backward g, blended) between the known frames' latent points,
  decoded as the pipeline's default `capture` decoding decodes generated frames: GP mean plus the correction
  joining them to the real frames on both sides, blended with the cubic Hermite of the real frames by the gap's
  span (join_generated_runs, synth/pose_decoding.h);
- GP mean (paper): the same latent path, plain GP mean (the paper's decoding);
- f only: the fallback, f run forward from the two frames before the gap, joined and blended as in the pipeline;
- f only (paper): the same, plain GP mean;
- pose lerp: a linear blend in pose space from the last frame before the gap to the first after it;
- cubic Hermite: a cubic in pose space through those two frames with the real one-frame velocities there.

Scored on the world positions of the evaluation joints (cm) against the real gap frames: mean position error,
mean velocity error, the velocity jump at the two joins (|v_after - v_before| at each end, cm/s; the capture's own
jump over the same frames is reported as `real`), and the jerk ratio (mean jerk over the gap and its known frames,
at the model rate, to the real frames' over the same span). Means with 95 % intervals (t) over the gaps.
"""
import numpy as np

from eval import metrics as M

import os
import tempfile

GAP_SECONDS = (0.33, 0.6, 1.0, 2.0)
GAPS_PER_LENGTH = 10
MIN_PIECE_FRAMES = 12  # each stretch the model trains on keeps at least this many frames on either side of a gap
METHODS = ("pipeline", "GP mean (paper)", "f only", "f only (paper)", "pose lerp", "cubic Hermite")


def gap_starts(frames, length, count, seed):
    """count non-overlapping gap starts a (gap = frames a .. a+length-1), one inside each of `count` equal
    stretches of the take, with MIN_PIECE_FRAMES kept between gaps and at the ends; seeded."""
    rng = np.random.default_rng(seed)
    bins = np.linspace(0, frames, count + 1).astype(int)
    starts = []
    for lo, hi in zip(bins[:-1], bins[1:]):
        first, last = lo + MIN_PIECE_FRAMES, hi - MIN_PIECE_FRAMES - length
        if last >= first:
            starts.append(int(rng.integers(first, last + 1)))
    return np.asarray(starts, dtype=int)


def train_without_gaps(cb, motion, starts, length, gpdm_config):
    """A motion-only model trained on `motion` (at the model rate) with the gaps cut out: the stretches between them
    are its training sequences. Returns (model, first row of every stretch in model.latent)."""
    cuts = [0]
    for a in starts:
        cuts += [int(a), int(a) + length]
    cuts.append(motion.frames)
    with tempfile.TemporaryDirectory(prefix="coverbal_gaps_") as tmp:
        takes, rows, row = [], [], 0
        for k in range(0, len(cuts), 2):
            piece = cb.resample(motion, motion.fps)  # a copy
            piece.channels = np.ascontiguousarray(np.asarray(motion.channels)[cuts[k]:cuts[k + 1]])
            path = os.path.join(tmp, f"piece{k // 2:02d}.bvh")
            cb.write_bvh(path, piece)
            takes.append((path, ""))
            rows.append(row)
            row += cuts[k + 1] - cuts[k]
        model = cb.train_model(takes, gpdm=gpdm_config, fps=motion.fps)
    return model, rows


def fill(cb, model, Y, a, length, method, ends=None, blend_fps=None):
    """Pose vectors [length + 4][D] for frames a-2 .. a+length+1 of Y [F][D]: the known frames real, the gap filled
    by `method`. ends [4][Q]: the known frames' latent points (default: projected into the model's latent space).
    blend_fps: the rate join_generated_runs blends the joined methods with the Hermite at (default the model's, as
    the pipeline does; 0: no blend, the GP's shape alone)."""
    clip = np.array(Y[a - 2:a + length + 2], dtype=float)
    known = np.zeros(len(clip), dtype=bool)
    known[[0, 1, -2, -1]] = True
    gpdm = model.gpdm
    if method in ("pose lerp", "cubic Hermite"):
        p0, p1 = clip[1], clip[-2]
        u = (np.arange(1, length + 1) / (length + 1))[:, None]
        if method == "pose lerp":
            clip[2:-2] = p0 + (p1 - p0) * u
        else:
            m0 = (clip[1] - clip[0]) * (length + 1)
            m1 = (clip[-1] - clip[-2]) * (length + 1)
            h00, h10 = 2 * u ** 3 - 3 * u ** 2 + 1, u ** 3 - 2 * u ** 2 + u
            h01, h11 = -2 * u ** 3 + 3 * u ** 2, u ** 3 - u ** 2
            clip[2:-2] = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1
        return clip
    if ends is None:
        ends = np.asarray(gpdm.project_all(np.ascontiguousarray(clip[known])))
    if method.startswith("f only"):
        path = [ends[0], ends[1]]
        for _ in range(length):
            path.append(np.asarray(model.forward.predict(path[-2], path[-1])))
        latent = np.vstack(path + [ends[2], ends[3]])
    else:
        latent = np.asarray(cb.synth_transition(np.ascontiguousarray(ends), length + 4, model.forward,
                                                model.backward)["path"])
    mean = np.asarray(gpdm.predict_mean(np.ascontiguousarray(latent)))
    if method.endswith("(paper)"):
        clip[2:-2] = mean[2:-2]
        return clip
    return np.asarray(cb.join_generated_runs(mean, clip, known.tolist(),
                                             model.fps if blend_fps is None else blend_fps))


def _interval(values):
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if len(v) < 2:
        return float(v.mean()) if len(v) else float("nan"), float("nan")
    from scipy import stats
    half = stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v))
    return float(v.mean()), float(half)


def gap_test(cb, motion, joints, positions, gpdm_config, seed=0, seconds=GAP_SECONDS, count=GAPS_PER_LENGTH, log=None):
    """motion: a take at the model rate; joints: the pose vector's joints; positions(pose_vectors [F][D]) -> world
    positions [F][J][3] in cm; gpdm_config: how the gap models are trained (the evaluation's settings). Returns
    {seconds: {method: {metric: (mean, ci95 half width)}, 'real': ...}}."""
    Y = np.asarray(cb.pose_vectors(motion, joints)[0])
    fps = motion.fps
    out = {}
    for s in seconds:
        length = max(1, int(round(s * fps)))
        starts = gap_starts(len(Y), length, count, seed + length)
        model, rows = train_without_gaps(cb, motion, starts, length, gpdm_config)
        if log:
            log(f"gap test: {len(starts)} gaps of {length} frames, model trained on the rest")
        X = np.asarray(model.latent)
        per = {m: {"position_cm": [], "velocity_cm_s": [], "join_jump_cm_s": [], "jerk_ratio": []} for m in METHODS}
        real_jump = []
        for k, a in enumerate(starts):
            after = rows[k + 1]  # the stretch after gap k starts here in the model's rows
            ends = np.vstack([X[after - 2], X[after - 1], X[after], X[after + 1]])
            real = Y[a - 2:a + length + 2]
            P_real = positions(real)
            v_real = np.diff(P_real, axis=0) * fps
            real_jump.append(np.mean([np.linalg.norm(v_real[1] - v_real[0], axis=-1).mean(),
                                      np.linalg.norm(v_real[-1] - v_real[-2], axis=-1).mean()]))
            jerk_real = M.derivative_norms(P_real, fps, 3).mean()
            for m in METHODS:
                P = positions(fill(cb, model, Y, a, length, m, ends))
                v = np.diff(P, axis=0) * fps
                per[m]["position_cm"].append(np.linalg.norm(P[2:-2] - P_real[2:-2], axis=-1).mean())
                per[m]["velocity_cm_s"].append(np.linalg.norm(v[1:-1] - v_real[1:-1], axis=-1).mean())
                per[m]["join_jump_cm_s"].append(np.mean([np.linalg.norm(v[1] - v[0], axis=-1).mean(),
                                                         np.linalg.norm(v[-1] - v[-2], axis=-1).mean()]))
                per[m]["jerk_ratio"].append(M.derivative_norms(P, fps, 3).mean() / jerk_real)
        out[s] = {m: {k: _interval(v) for k, v in d.items()} for m, d in per.items()}
        out[s]["real"] = {"join_jump_cm_s": _interval(real_jump), "gaps": len(starts), "frames": length}
    return out


def gap_table(results_by_direction):
    """Markdown lines: one row per direction, gap length and method."""
    md = ["| train → test | gap | method | position error (cm) | velocity error (cm/s) | join velocity jump (cm/s) | "
          "jerk / real |", "|---|---|---|---|---|---|---|"]
    for direction, res in results_by_direction.items():
        for s, row in res.items():
            real = row["real"]
            for m in METHODS:
                cells = []
                for key in ("position_cm", "velocity_cm_s", "join_jump_cm_s", "jerk_ratio"):
                    mean, half = row[m][key]
                    fmt = "{:.2f} ± {:.2f}" if key in ("position_cm", "jerk_ratio") else "{:.1f} ± {:.1f}"
                    cells.append(fmt.format(mean, half))
                md.append(f"| {direction} | {s:g} s ({real['frames']} frames) | {m} | " + " | ".join(cells) + " |")
            md.append(f"| {direction} | {s:g} s | capture (real) | – | – | "
                      f"{real['join_jump_cm_s'][0]:.1f} ± {real['join_jump_cm_s'][1]:.1f} | 1 |")
    return md

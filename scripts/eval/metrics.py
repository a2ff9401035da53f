# SPDX-License-Identifier: GPL-3.0-or-later
"""Objective motion-quality metrics on joint world positions.

Every motion is an array P [F][J][3] (frames, joints, xyz; any unit, the report uses cm) sampled at `fps`, so
any skeleton works. Definitions, sources and caveats are in docs/evaluation.md; the short version:

- jerk / acceleration (GENEA 2020 numerical evaluations, Kucherenko et al. 2021): mean over frames of the
  norm of the 3rd / 2nd finite difference of each joint's position, times fps^3 / fps^2.
- Hellinger distance between speed histograms (same source): H(p, q) = sqrt(1 - sum_b sqrt(p_b q_b)),
  p, q the normalised histograms of per-frame joint speed on shared bins. 0 = identical, 1 = disjoint.
- beat alignment (BEAT, Liu et al. 2022; EMAGE, Liu et al. 2024): motion beats are local minima of a
  joint's speed (not at rest); score = mean over audio onsets a of exp(-min_m (a - m)^2 / (2 sigma^2)),
  averaged over joints. 1 = every onset has a motion beat exactly on it.
- label agreement: accuracy, Cohen's kappa and the gesture-class F1 of two label tracks.
- amount of motion / diversity: mean joint speed and pose variance (mean per-coordinate variance).
- transition naturalness: distance of each (pose, velocity * tau) feature to its nearest training frame.
"""
import numpy as np


def _check_positions(P):
    P = np.asarray(P, dtype=float)
    if P.ndim != 3 or P.shape[2] != 3:
        raise ValueError(f"positions must be [F][J][3], got shape {P.shape}")
    return P


# ---- derivatives -----------------------------------------------------------------------------------------

def derivative_norms(P, fps, order):
    """|d^order p / dt^order| per frame and joint by forward finite differences: [F - order][J]."""
    P = _check_positions(P)
    if P.shape[0] <= order:
        raise ValueError(f"need more than {order} frames for a derivative of order {order}, got {P.shape[0]}")
    d = np.diff(P, n=order, axis=0) * float(fps) ** order
    return np.linalg.norm(d, axis=2)


def path_derivative_norms(Y, fps, order):
    """|d^order y / dt^order| per frame of any path Y [F][D] (e.g. pose vectors), forward finite differences over
    all coordinates at once: [F - order]; entry i spans frames i .. i + order."""
    Y = np.asarray(Y, dtype=float)
    if Y.ndim != 2:
        raise ValueError(f"path must be [F][D], got shape {Y.shape}")
    if Y.shape[0] <= order:
        raise ValueError(f"need more than {order} frames for a derivative of order {order}, got {Y.shape[0]}")
    return np.linalg.norm(np.diff(Y, n=order, axis=0), axis=1) * float(fps) ** order


def percentile_rank(values, reference):
    """Percentile rank (0..100) of each value within the reference sample: the share of reference values <= it."""
    ref = np.sort(np.ravel(reference))
    return 100.0 * np.searchsorted(ref, values, side="right") / len(ref)


def joint_speed(P, fps):
    """Speed |dp/dt| [F - 1][J]."""
    return derivative_norms(P, fps, 1)


def mean_acceleration(P, fps):
    """Average acceleration magnitude per joint [J] (units / s^2)."""
    return derivative_norms(P, fps, 2).mean(axis=0)


def mean_jerk(P, fps):
    """Average jerk magnitude per joint [J] (units / s^3)."""
    return derivative_norms(P, fps, 3).mean(axis=0)


# ---- speed histograms ------------------------------------------------------------------------------------

def histogram(values, edges):
    """Normalised histogram (sums to 1) of values on the bin edges [B + 1]; values above the last edge go
    into the last bin so no mass is lost."""
    v = np.clip(np.ravel(values), edges[0], edges[-1])
    h, _ = np.histogram(v, bins=edges)
    total = h.sum()
    if total == 0:
        raise ValueError("histogram of no values")
    return h / total


def hellinger(p, q):
    """Hellinger distance of two discrete distributions on the same bins, in [0, 1]."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    if p.shape != q.shape:
        raise ValueError(f"histograms differ in shape: {p.shape} vs {q.shape}")
    p = p / p.sum()
    q = q / q.sum()
    bc = np.sqrt(p * q).sum()  # Bhattacharyya coefficient
    return float(np.sqrt(max(0.0, 1.0 - bc)))


def speed_hellinger(P, Q, fps, bin_width, max_speed):
    """Per-joint Hellinger distance [J] between the speed histograms of motions P and Q (same joints)."""
    sp, sq = joint_speed(P, fps), joint_speed(Q, fps)
    if sp.shape[1] != sq.shape[1]:
        raise ValueError("the two motions have different joint counts")
    edges = np.arange(0.0, max_speed + bin_width, bin_width)
    return np.array([hellinger(histogram(sp[:, j], edges), histogram(sq[:, j], edges)) for j in range(sp.shape[1])])


# ---- beats -----------------------------------------------------------------------------------------------

def local_minima(x, order=1):
    """Indices i where x[i] is strictly below every neighbour within `order` frames (ends excluded)."""
    x = np.asarray(x, dtype=float)
    n = len(x)
    idx = []
    for i in range(order, n - order):
        window = np.concatenate([x[i - order:i], x[i + 1:i + 1 + order]])
        if np.all(x[i] < window):
            idx.append(i)
    return np.array(idx, dtype=int)


def central_speed(P, fps):
    """Speed per frame [F][J] by central differences (|p_{t+1} - p_{t-1}| fps / 2), one-sided at the ends, so
    sample t sits at time t / fps (as in the BEAT/EMAGE beat code)."""
    P = _check_positions(P)
    if P.shape[0] < 3:
        raise ValueError(f"need at least 3 frames for central differences, got {P.shape[0]}")
    v = np.empty(P.shape[:2])
    v[1:-1] = np.linalg.norm(P[2:] - P[:-2], axis=2) * fps / 2.0
    v[0] = np.linalg.norm(P[1] - P[0], axis=1) * fps
    v[-1] = np.linalg.norm(P[-1] - P[-2], axis=1) * fps
    return v


def motion_beats(P, fps, order=7, min_relative_speed=0.3, speed_scale=None):
    """Motion beat times per joint (list of [n_j] arrays, seconds): local minima of the joint's speed.

    As in the EMAGE metric code: speed by central differences, divided per joint by speed_scale [J] (EMAGE:
    the training data's mean joint speed; default here: this motion's own mean speed); a frame is a beat if
    its speed is strictly below the `order` frames on each side (scipy argrelextrema) and its relative speed
    is above min_relative_speed, so the noise minima of a joint at rest are not beats.
    """
    V = central_speed(P, fps)
    scale = V.mean(axis=0) if speed_scale is None else np.asarray(speed_scale, dtype=float)
    rel = V / np.maximum(scale, 1e-12)[None, :]
    beats = []
    for j in range(V.shape[1]):
        m = local_minima(rel[:, j], order)
        m = m[rel[m, j] > min_relative_speed]
        beats.append(m / fps)
    return beats


def beat_alignment(onsets_s, beats_s, sigma_s=0.3):
    """Mean over onsets of exp(-d^2 / (2 sigma^2)), d = distance to the nearest motion beat (seconds).
    0 if there are no motion beats; NaN if there are no onsets."""
    onsets = np.asarray(onsets_s, dtype=float)
    beats = np.sort(np.asarray(beats_s, dtype=float))
    if len(onsets) == 0:
        return float("nan")
    if len(beats) == 0:
        return 0.0
    pos = np.searchsorted(beats, onsets)
    left = beats[np.clip(pos - 1, 0, len(beats) - 1)]
    right = beats[np.clip(pos, 0, len(beats) - 1)]
    d = np.minimum(np.abs(onsets - left), np.abs(onsets - right))
    return float(np.mean(np.exp(-d ** 2 / (2.0 * sigma_s ** 2))))


def beat_alignment_motion(onsets_s, P, fps, sigma_s=0.3, order=7, min_relative_speed=0.3, speed_scale=None):
    """beat_alignment averaged over joints (per-joint motion beats, see motion_beats), as BEAT/EMAGE do."""
    beats = motion_beats(P, fps, order, min_relative_speed, speed_scale)
    return float(np.mean([beat_alignment(onsets_s, b, sigma_s) for b in beats]))


# ---- labels ----------------------------------------------------------------------------------------------

def label_agreement(reference, predicted, positive=1):
    """dict(accuracy, kappa, f1 of the `positive` class, positive_rate_ref, positive_rate_pred) of two label
    tracks, truncated to the shorter one."""
    r = np.asarray(reference, dtype=int)
    p = np.asarray(predicted, dtype=int)
    n = min(len(r), len(p))
    if n == 0:
        raise ValueError("empty label track")
    r, p = r[:n], p[:n]
    acc = float(np.mean(r == p))
    classes = np.union1d(r, p)
    pe = sum(np.mean(r == c) * np.mean(p == c) for c in classes)  # chance agreement
    kappa = float((acc - pe) / (1.0 - pe)) if pe < 1.0 else (1.0 if acc == 1.0 else 0.0)
    tp = np.sum((r == positive) & (p == positive))
    fp = np.sum((r != positive) & (p == positive))
    fn = np.sum((r == positive) & (p != positive))
    f1 = float(2 * tp / (2 * tp + fp + fn)) if (2 * tp + fp + fn) > 0 else 1.0
    return {"accuracy": acc, "kappa": kappa, "f1": f1,
            "positive_rate_ref": float(np.mean(r == positive)), "positive_rate_pred": float(np.mean(p == positive))}


# ---- amount of motion, diversity -------------------------------------------------------------------------

def balanced_accuracy(reference, predicted):
    """Mean over the reference's classes of the fraction of that class's frames predicted as it (recall)."""
    reference, predicted = np.asarray(reference), np.asarray(predicted)
    return float(np.mean([np.mean(predicted[reference == k] == k) for k in np.unique(reference)]))


def mean_speed(P, fps):
    """Mean speed per joint [J]."""
    return joint_speed(P, fps).mean(axis=0)


def pose_variance(P):
    """Per joint [J]: mean over x, y, z of the variance over frames of the position (units^2)."""
    P = _check_positions(P)
    return P.var(axis=0).mean(axis=1)


# ---- transition naturalness ------------------------------------------------------------------------------

def pose_velocity_features(P, fps, tau_s=0.1):
    """Per frame k >= 1: [positions of all joints, (p_k - p_{k-1}) * fps * tau] -> [F - 1][6J]. tau turns a
    velocity into the displacement over tau seconds, so both halves are in position units."""
    P = _check_positions(P)
    v = np.diff(P, axis=0) * fps * tau_s
    return np.concatenate([P[1:].reshape(len(v), -1), v.reshape(len(v), -1)], axis=1)


def nearest_distances(queries, reference, chunk=512):
    """Euclidean distance of every query row [M][D] to its nearest reference row [N][D] (brute force)."""
    Q = np.asarray(queries, dtype=float)
    R = np.asarray(reference, dtype=float)
    if Q.shape[1] != R.shape[1]:
        raise ValueError(f"feature sizes differ: {Q.shape[1]} vs {R.shape[1]}")
    r2 = np.einsum("ij,ij->i", R, R)
    out = np.empty(len(Q))
    for s in range(0, len(Q), chunk):
        q = Q[s:s + chunk]
        d2 = np.einsum("ij,ij->i", q, q)[:, None] - 2.0 * q @ R.T + r2[None, :]
        out[s:s + chunk] = np.sqrt(np.maximum(d2.min(axis=1), 0.0))
    return out


def transition_naturalness(P, training_P, fps, tau_s=0.1, frame_mask=None):
    """Mean distance of the (pose, velocity) features of P to the nearest training frame; frame_mask [F]
    (bool) restricts the mean to those frames (e.g. transition windows). NaN if the mask selects none."""
    d = nearest_distances(pose_velocity_features(P, fps, tau_s), pose_velocity_features(training_P, fps, tau_s))
    if frame_mask is not None:
        m = np.asarray(frame_mask, dtype=bool)[1:len(d) + 1]
        if not m.any():
            return float("nan")
        d = d[m]
    return float(d.mean())


# ---- smoothness against glitch-free capture ------------------------------------------------------------------

# A tracking glitch: some joint moves further than this in one frame at 30 fps (4.5 m/s; the fastest real wrist
# strokes in the shared ZEGGS takes reach 2.4 m/s; glitches seen in other takes jump 20-37 cm). Frames within GLITCH_PAD_S of one are
# left out of every smoothness measure, for the capture and for the systems alike (docs/evaluation.md).
GLITCH_SPEED_CM_S = 450.0
GLITCH_PAD_S = 0.5
TREMOR_BAND_HZ = (4.0, 15.0)   # wrist-velocity power in this band: the decoding tremor
BAND_WINDOW_S = 2.0            # periodogram windows (Hann, half overlap) wholly inside glitch-free stretches


def glitch_free(P, fps, speed_cm_s=GLITCH_SPEED_CM_S, pad_s=GLITCH_PAD_S):
    """bool [F]: frames farther than pad_s from any one-frame jump faster than speed_cm_s (P in cm)."""
    P = _check_positions(P)
    fast = (joint_speed(P, fps) > speed_cm_s).any(axis=1)  # [F-1], step k -> k+1
    bad = np.zeros(P.shape[0], dtype=bool)
    pad = int(round(pad_s * fps))
    for k in np.flatnonzero(fast):
        bad[max(0, k - pad):k + 2 + pad] = True
    return ~bad


def _windows_valid(valid, span):
    """bool [F - span]: sample k (frames k .. k + span) lies wholly in valid frames."""
    v = np.asarray(valid, dtype=int)
    c = np.concatenate([[0], np.cumsum(v)])
    return (c[span + 1:] - c[:-span - 1]) == span + 1


def band_power(P, fps, valid, band=TREMOR_BAND_HZ, window_s=BAND_WINDOW_S, joints=(0, 1)):
    """Mean wrist-velocity power in `band` (Hz) per periodogram window, over Hann windows of window_s (half
    overlap) that lie wholly in valid frames; joints: the wrists' indices in P. nan if no window fits."""
    P = _check_positions(P)
    V = np.diff(P[:, list(joints)], axis=0) * fps  # [F-1][2][3]
    n = int(round(window_s * fps))
    ok = _windows_valid(valid, n)  # a window of n velocity samples spans n + 1 frames
    hann = np.hanning(n)
    freqs = np.fft.rfftfreq(n, 1.0 / fps)
    in_band = (freqs >= band[0]) & (freqs <= band[1])
    powers = []
    for k in range(0, len(V) - n + 1, n // 2):
        if k >= len(ok) or not ok[k]:
            continue
        w = V[k:k + n] - V[k:k + n].mean(axis=0)
        spec = np.abs(np.fft.rfft(w * hann[:, None, None], axis=0)) ** 2
        powers.append(spec[in_band].sum() / (hann ** 2).sum())
    return float(np.mean(powers)) if powers else float("nan")


def smoothness(P, fps, valid=None, wrists=(0, 1)):
    """dict(jerk, acceleration, wrist_speed, band_power, valid_share) over glitch-free frames: jerk and acceleration
    averaged over all joints of P, speed over the wrists (their indices in P)."""
    P = _check_positions(P)
    valid = glitch_free(P, fps) if valid is None else np.asarray(valid, dtype=bool)
    out = {"valid_share": float(valid.mean())}
    for key, order in (("wrist_speed", 1), ("acceleration", 2), ("jerk", 3)):
        d = derivative_norms(P, fps, order)
        if key == "wrist_speed":
            d = d[:, list(wrists)]
        ok = _windows_valid(valid, order)
        out[key] = float(d[ok].mean()) if ok.any() else float("nan")
    out["band_power"] = band_power(P, fps, valid, joints=wrists)
    return out

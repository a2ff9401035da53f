# SPDX-License-Identifier: GPL-3.0-or-later
"""Evaluation metrics (scripts/eval/metrics.py, audio.py) on signals with known answers: analytic jerk and
acceleration of sines and circles, Hellinger distances of identical / disjoint / hand-computed histograms,
beat alignment of speed minima placed on the onsets, label agreement against hand-counted confusion
matrices, nearest-neighbour distances against a brute-force loop, click-track onsets."""

import numpy as np
import pytest

from eval import metrics as M  # noqa: E402
from eval import audio as A  # noqa: E402


def sine_motion(amplitude, omega, fps, seconds, joints=1):
    t = np.arange(int(round(seconds * fps))) / fps
    P = np.zeros((len(t), joints, 3))
    P[:, :, 0] = amplitude * np.sin(omega * t)[:, None]
    return P


# ---- jerk / acceleration -----------------------------------------------------------------------------------

def test_sine_jerk_and_acceleration_match_analytic_means():
    # x = A sin(wt): |x'''| = A w^3 |cos|, |x''| = A w^2 |sin|; over whole periods the mean of |cos| is 2/pi.
    A_, w, fps = 10.0, 2 * np.pi * 1.5, 240.0
    P = sine_motion(A_, w, fps, seconds=4.0)  # 6 whole periods
    jerk = M.mean_jerk(P, fps)[0]
    acc = M.mean_acceleration(P, fps)[0]
    assert jerk == pytest.approx(A_ * w ** 3 * 2 / np.pi, rel=0.01)
    assert acc == pytest.approx(A_ * w ** 2 * 2 / np.pi, rel=0.01)


def test_circle_has_constant_jerk_and_speed():
    r, w, fps = 5.0, 3.0, 500.0
    t = np.arange(2000) / fps
    P = np.stack([r * np.cos(w * t), r * np.sin(w * t), np.full_like(t, 7.0)], axis=1)[:, None, :]
    j = M.derivative_norms(P, fps, 3)[:, 0]
    assert np.allclose(j, r * w ** 3, rtol=0.01)
    assert np.allclose(M.joint_speed(P, fps)[:, 0], r * w, rtol=0.001)


def test_still_and_linear_motion():
    fps = 30.0
    P = np.zeros((50, 2, 3))
    P[:, 1, 2] = 4.0 * np.arange(50) / fps  # joint 1 moves at 4 units/s along z
    assert np.allclose(M.mean_speed(P, fps), [0.0, 4.0])
    assert np.allclose(M.mean_acceleration(P, fps), 0.0, atol=1e-9)
    assert np.allclose(M.mean_jerk(P, fps), 0.0, atol=1e-6)
    with pytest.raises(ValueError):
        M.mean_jerk(P[:3], fps)
    with pytest.raises(ValueError):
        M.mean_jerk(P[:, :, :2], fps)


def test_jerk_scales_with_amplitude_and_frequency_cubed():
    fps = 240.0
    base = M.mean_jerk(sine_motion(1.0, 2 * np.pi, fps, 3.0), fps)[0]
    assert M.mean_jerk(sine_motion(3.0, 2 * np.pi, fps, 3.0), fps)[0] == pytest.approx(3 * base, rel=1e-9)
    assert M.mean_jerk(sine_motion(1.0, 4 * np.pi, fps, 3.0), fps)[0] == pytest.approx(8 * base, rel=0.01)


# ---- Hellinger -----------------------------------------------------------------------------------------------

def test_hellinger_identical_disjoint_and_known_value():
    p = np.array([0.2, 0.3, 0.5])
    assert M.hellinger(p, p) == pytest.approx(0.0, abs=1e-12)
    assert M.hellinger([1, 0, 0], [0, 0, 1]) == pytest.approx(1.0)
    # p = (1/2, 1/2), q = (1, 0): BC = sqrt(1/2), H = sqrt(1 - sqrt(1/2))
    assert M.hellinger([0.5, 0.5], [1.0, 0.0]) == pytest.approx(np.sqrt(1 - np.sqrt(0.5)))
    assert M.hellinger([2, 2], [5, 0]) == pytest.approx(np.sqrt(1 - np.sqrt(0.5)))  # counts are normalised
    assert M.hellinger(p, [0.5, 0.4, 0.1]) == pytest.approx(M.hellinger([0.5, 0.4, 0.1], p))
    with pytest.raises(ValueError):
        M.hellinger([1, 0], [1, 0, 0])


def test_speed_hellinger_of_motions():
    fps = 30.0
    rng = np.random.default_rng(0)
    P = np.cumsum(rng.normal(size=(400, 2, 3)), axis=0)
    assert np.allclose(M.speed_hellinger(P, P, fps, 5.0, 400.0), 0.0, atol=1e-12)
    still = np.zeros_like(P)
    fast = np.zeros_like(P)
    fast[:, :, 0] = 50.0 * np.arange(400)[:, None] / fps  # 50 units/s, a different bin from 0
    assert np.allclose(M.speed_hellinger(still, fast, fps, 5.0, 400.0), 1.0)
    # speeds above the last edge land in the last bin instead of vanishing
    h = M.histogram([1.0, 1000.0], np.array([0.0, 10.0, 20.0]))
    assert np.allclose(h, [0.5, 0.5])


# ---- beat alignment ------------------------------------------------------------------------------------------

def pulsing_motion(fps, seconds, period, base=20.0, swing=10.0):
    """1-joint motion along x with speed base + swing cos(2 pi t / period): x = base t + swing period / (2 pi)
    sin(2 pi t / period). Its central difference is base + swing c cos(2 pi t / period), c = sinc factor < 1,
    so the speed minima sit exactly at t = period / 2 + n period."""
    t = np.arange(int(round(seconds * fps)) + 1) / fps
    P = np.zeros((len(t), 1, 3))
    P[:, 0, 0] = base * t + swing * period / (2 * np.pi) * np.sin(2 * np.pi * t / period)
    return P


def test_beat_alignment_is_one_when_speed_minima_sit_on_onsets():
    fps, period = 100.0, 0.5
    P = pulsing_motion(fps, 5.0, period)
    beats = M.motion_beats(P, fps, order=7)[0]
    expected = period / 2 + period * np.arange(10)
    assert np.allclose(beats, expected[:len(beats)]) and len(beats) == 10, beats
    assert M.beat_alignment_motion(expected, P, fps, sigma_s=0.1, order=7) == pytest.approx(1.0)
    # onsets 0.05 s late: every one scores exp(-0.05^2 / (2 sigma^2))
    assert M.beat_alignment(expected + 0.05, beats, 0.1) == pytest.approx(np.exp(-0.05 ** 2 / (2 * 0.1 ** 2)))
    # onsets halfway between beats: exp(-(period/2)^2 / (2 sigma^2))
    assert M.beat_alignment(expected[:-1] + period / 2, beats, 0.1) == pytest.approx(np.exp(-0.25 ** 2 / 0.02))
    assert M.beat_alignment([5.0], [1.0, 9.0], 0.1) < 1e-100


def test_beat_alignment_edge_cases_and_rest_minima():
    assert np.isnan(M.beat_alignment([], [1.0]))  # no onsets
    assert M.beat_alignment([1.0], []) == 0.0
    fps = 100.0
    moving = pulsing_motion(fps, 2.0, 0.5)
    # then 2 s at rest with sub-millimetre jitter: its many speed minima are below 0.3 x the mean speed
    rest = moving[-1] + 1e-4 * np.random.default_rng(0).normal(size=(200, 1, 3))
    P = np.concatenate([moving, rest])
    beats = M.motion_beats(P, fps, order=3)[0]
    assert np.allclose(beats, [0.25, 0.75, 1.25, 1.75]), beats
    assert len(M.motion_beats(P, fps, order=3, min_relative_speed=0.0)[0]) > 10  # unfiltered: the jitter too
    # a given scale: relative to a huge training speed nothing counts as moving
    assert len(M.motion_beats(P, fps, order=3, speed_scale=[1e6])[0]) == 0


def test_central_speed():
    fps = 10.0
    P = np.zeros((5, 1, 3))
    P[:, 0, 1] = [0.0, 1.0, 3.0, 6.0, 10.0]
    assert np.allclose(M.central_speed(P, fps)[:, 0], [10.0, 15.0, 25.0, 35.0, 40.0])


def test_local_minima_are_strict():
    assert list(M.local_minima([3, 1, 3, 2, 2, 3, 0, 5], order=1)) == [1, 6]
    assert list(M.local_minima([3, 2, 1, 2, 3], order=2)) == [2]


# ---- labels --------------------------------------------------------------------------------------------------

def test_label_agreement_known_confusion():
    ref = np.array([1, 1, 1, 1, 0, 0, 0, 0, 0, 0])
    pred = np.array([1, 1, 1, 0, 1, 0, 0, 0, 0, 0])
    a = M.label_agreement(ref, pred)
    assert a["accuracy"] == pytest.approx(0.8)
    pe = 0.4 * 0.4 + 0.6 * 0.6  # chance agreement from the marginals
    assert a["kappa"] == pytest.approx((0.8 - pe) / (1 - pe))
    assert a["f1"] == pytest.approx(2 * 3 / (2 * 3 + 1 + 1))
    assert M.label_agreement(ref, ref)["kappa"] == pytest.approx(1.0)
    # inverted: accuracy 0, chance agreement 0.4 * 0.6 + 0.6 * 0.4 = 0.48
    assert M.label_agreement(ref, 1 - ref)["kappa"] == pytest.approx(-0.48 / 0.52)


def test_label_agreement_inverse_balanced_is_minus_one_and_truncates():
    ref = np.array([0, 1] * 10)
    assert M.label_agreement(ref, 1 - ref)["kappa"] == pytest.approx(-1.0)
    a = M.label_agreement(ref, np.concatenate([ref, [1, 1, 1]]))  # longer prediction is truncated
    assert a["accuracy"] == 1.0
    with pytest.raises(ValueError):
        M.label_agreement([], [1])


# ---- amount of motion, naturalness --------------------------------------------------------------------------

def test_pose_variance_of_known_signal():
    P = np.zeros((1000, 1, 3))
    P[::2, 0, 0] = 3.0   # x alternates 3, -3: variance 9; y, z constant
    P[1::2, 0, 0] = -3.0
    assert M.pose_variance(P)[0] == pytest.approx(9.0 / 3.0)


def test_nearest_distances_match_brute_force():
    rng = np.random.default_rng(1)
    Q, R = rng.normal(size=(300, 5)), rng.normal(size=(700, 5))
    brute = np.array([np.min(np.linalg.norm(R - q, axis=1)) for q in Q])
    assert np.allclose(M.nearest_distances(Q, R, chunk=64), brute, atol=1e-9)


def test_transition_naturalness_offsets():
    fps = 30.0
    rng = np.random.default_rng(2)
    train = np.cumsum(rng.normal(scale=0.5, size=(200, 2, 3)), axis=0)
    assert M.transition_naturalness(train, train, fps) == pytest.approx(0.0, abs=1e-6)
    still_train = np.zeros((50, 2, 3))
    moved = still_train.copy()
    moved[:, 0, :] = [3.0, 4.0, 0.0]  # a still pose 5 units away from the only training pose
    assert M.transition_naturalness(moved, still_train, fps) == pytest.approx(5.0)
    mask = np.zeros(50, dtype=bool)
    assert np.isnan(M.transition_naturalness(moved, still_train, fps, frame_mask=mask))
    # velocity counts: the training pose held still, the query passing through it at speed v
    passing = np.zeros((50, 2, 3))
    passing[:, 0, 0] = 10.0 * (np.arange(50) - 25) / fps
    d = M.nearest_distances(M.pose_velocity_features(passing, fps, 0.1), M.pose_velocity_features(still_train, fps, 0.1))
    assert d.min() >= 10.0 * 0.1 - 1e-9  # velocity term alone is v * tau = 1


# ---- audio onsets ---------------------------------------------------------------------------------------------

def test_click_track_onsets_found_at_their_times():
    rate = 16000
    x = np.zeros(int(4.0 * rate))
    rng = np.random.default_rng(3)
    x += 1e-4 * rng.normal(size=len(x))
    clicks = [0.5, 1.1, 1.8, 2.2, 3.3]
    for c in clicks:
        s = int(c * rate)
        x[s:s + 400] += 0.5 * rng.normal(size=400) * np.exp(-np.arange(400) / 80.0)
    strength, hop = A.onset_strength(x, rate)
    onsets = A.pick_peaks(strength, hop)
    assert len(onsets) == len(clicks), onsets
    assert np.max(np.abs(onsets - np.array(clicks))) < 0.035


def test_silence_has_no_onsets():
    strength, hop = A.onset_strength(np.zeros(16000), 16000)
    assert len(A.pick_peaks(strength, hop)) == 0


def test_balanced_accuracy_against_scikit_learn():
    from sklearn.metrics import balanced_accuracy_score
    rng = np.random.default_rng(4)
    truth = rng.integers(0, 3, 500)
    pred = np.where(rng.random(500) < 0.7, truth, rng.integers(0, 3, 500))
    assert abs(M.balanced_accuracy(truth, pred) - balanced_accuracy_score(truth, pred)) < 1e-12


# ---- smoothness against glitch-free capture ---------------------------------------------------------------------

def test_glitch_free_leaves_out_a_padded_window_around_a_one_frame_jump():
    fps = 30.0
    P = sine_motion(10.0, 2 * np.pi * 0.5, fps, seconds=10.0, joints=2)
    assert M.glitch_free(P, fps).all()  # 31 cm/s at most: no glitch
    P[150:152, 1, 1] += 25.0  # an elbow jumps 25 cm for two frames (750 cm/s in and out)
    ok = M.glitch_free(P, fps)
    pad = int(round(M.GLITCH_PAD_S * fps))
    assert not ok[149 - pad:153 + pad].any()
    assert ok[:149 - pad].all() and ok[153 + pad + 1:].all()
    # the smoothness measures skip it: the same as the glitch-free signal's
    clean = sine_motion(10.0, 2 * np.pi * 0.5, fps, seconds=10.0, joints=2)
    assert M.smoothness(P, fps, valid=ok)["jerk"] == pytest.approx(
        M.smoothness(clean, fps, valid=ok)["jerk"], rel=1e-12)
    assert M.smoothness(P, fps)["jerk"] < 2 * M.smoothness(clean, fps)["jerk"]
    assert M.smoothness(P, fps, valid=np.ones(len(P), bool))["jerk"] > 10 * M.smoothness(clean, fps)["jerk"]


def test_band_power_sees_a_tremor_in_the_band_and_not_a_slow_gesture():
    fps, seconds = 30.0, 20.0
    slow = sine_motion(10.0, 2 * np.pi * 0.7, fps, seconds)           # a 0.7 Hz gesture
    tremor = slow + sine_motion(0.3, 2 * np.pi * 8.0, fps, seconds)   # plus 3 mm at 8 Hz
    fast = slow + sine_motion(0.3, 2 * np.pi * 14.0, fps, seconds)    # 14 Hz: still inside 4-15 Hz
    valid = np.ones(len(slow), dtype=bool)
    base = M.band_power(slow, fps, valid, joints=(0,))
    assert M.band_power(tremor, fps, valid, joints=(0,)) > 20 * base
    assert M.band_power(fast, fps, valid, joints=(0,)) > 20 * base
    # Parseval: a one-sided periodogram normalised by the window's energy sums to n/2 times the mean square of the
    # velocity, (a/2) (A w)^2 with a = (sin(w/2fps) / (w/2fps))^2 for the one-frame difference's response
    n = int(round(M.BAND_WINDOW_S * fps))
    w = 2 * np.pi * 8.0
    a = (np.sin(w / (2 * fps)) / (w / (2 * fps))) ** 2
    expect = n / 2 * a * (0.3 * w) ** 2 / 2
    assert M.band_power(tremor, fps, valid, joints=(0,)) == pytest.approx(expect, rel=0.05)
    assert np.isnan(M.band_power(tremor, fps, np.zeros(len(slow), dtype=bool), joints=(0,)))


def test_smoothness_of_a_sine_matches_its_analytic_means():
    A_, w, fps = 10.0, 2 * np.pi * 1.5, 240.0
    P = sine_motion(A_, w, fps, seconds=4.0, joints=2)
    s = M.smoothness(P, fps)
    assert s["valid_share"] == 1.0
    assert s["jerk"] == pytest.approx(A_ * w ** 3 * 2 / np.pi, rel=0.01)
    assert s["acceleration"] == pytest.approx(A_ * w ** 2 * 2 / np.pi, rel=0.01)
    assert s["wrist_speed"] == pytest.approx(A_ * w * 2 / np.pi, rel=0.01)

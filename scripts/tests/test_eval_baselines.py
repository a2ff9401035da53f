# SPDX-License-Identifier: GPL-3.0-or-later
"""Baselines of the evaluation suite (scripts/eval/baselines.py): the linear blend, ridge regression and
smoothing on known signals, transition windows of a hand-made synthesis record, and, on the bundled demo
model, that replaying synthesis step by step reproduces _coverbal.generate exactly (the premise of the
linear-blend and random-selection variants)."""
import os

import numpy as np
import pytest

import repo
from eval import baselines as B  # noqa: E402

MODEL = repo.DEMO_MODEL
CLIP = os.path.join(repo.ASSETS, "speech", "jfk.flac")


def test_linear_blend_is_linear_inside_windows_and_untouched_outside():
    rng = np.random.default_rng(0)
    Y = rng.normal(size=(40, 3))
    out = B.linear_blend(Y, [(5, 15), (30, 34)])
    for a, b in [(5, 15), (30, 34)]:
        w = (np.arange(a, b + 1) - a) / (b - a)
        assert np.allclose(out[a:b + 1], (1 - w)[:, None] * Y[a] + w[:, None] * Y[b])
    keep = np.ones(40, dtype=bool)
    keep[6:15] = keep[31:34] = False
    assert np.array_equal(out[keep], Y[keep])


def test_transition_windows_map_the_interpolated_frames():
    synthesis = {"transitions": [{"output_start": 10, "length": 8, "accepted": True},
                                 {"output_start": 25, "length": 9, "accepted": False},  # fallback: not a window
                                 {"output_start": 40, "length": 5, "accepted": True}]}
    mask, windows = B.transition_windows(synthesis, 15.0, 30.0, 200)
    # path[1] = frame 11 -> 22 at 30 fps; path[M-2] = frame 16 -> 32
    assert windows == [(22, 32), (82, 86)]
    assert mask.sum() == 9 + 3 and mask[23] and not mask[22] and not mask[32]


def test_ridge_recovers_a_linear_map_and_context_window_shape():
    rng = np.random.default_rng(1)
    F = rng.normal(size=(500, 3))
    X = B.context_window(F, 2)
    assert X.shape == (500, 5 * 3 + 1)
    assert np.allclose(X[10, 6:9], F[10])  # the centre block is frame t itself
    assert np.allclose(X[0, 0:3], F[0])    # edge padding
    W_true = rng.normal(size=(X.shape[1], 4))
    W = B.ridge_fit(X, X @ W_true, alpha=1e-8)
    assert np.allclose(W, W_true, atol=1e-6)
    alpha, errors = B.choose_ridge_alpha(X, X @ W_true + 0.01 * rng.normal(size=(500, 4)), [1e-3, 1e4])
    assert alpha == 1e-3 and errors[0] < errors[1]


def test_gaussian_smoothing_keeps_constants_and_ramps_and_damps_noise():
    Y = np.tile([[2.0, -1.0]], (50, 1))
    assert np.allclose(B.gaussian_smooth(Y, 2.0), Y)
    ramp = np.arange(50, dtype=float)[:, None]
    assert np.allclose(B.gaussian_smooth(ramp, 2.0)[10:40], ramp[10:40])  # symmetric kernel: linear kept
    noise = np.random.default_rng(2).normal(size=(2000, 1))
    assert B.gaussian_smooth(noise, 2.0).std() < 0.5 * noise.std()
    assert B.gaussian_smooth(noise, 0.0) is not None and np.array_equal(B.gaussian_smooth(noise, 0.0), noise)


def test_direct_mapping_fits_a_smooth_target():
    rng = np.random.default_rng(3)
    F = rng.normal(size=(600, 2))
    Y = np.stack([np.convolve(F[:, 0], np.ones(5) / 5, mode="same"), F[:, 1]], axis=1)  # a windowed linear map
    dm = B.DirectMapping(half_width=3).fit([F], [Y])
    pred = dm.predict(F, smooth=False)
    inner = slice(3, -3)  # np.convolve zero-pads, context_window edge-pads: compare away from the ends
    assert np.mean((pred[inner] - Y[inner]) ** 2) < 1e-3 * np.mean(Y ** 2)


def test_shuffled_segment_labels_permutes_only_labels():
    seg = np.array([[0, 0, 0, 5], [1, 0, 5, 7], [0, 0, 12, 3], [1, 0, 15, 9]], dtype=np.int32)
    s = B.shuffled_segment_labels(seg, seed=4)
    assert np.array_equal(s[:, 1:], seg[:, 1:])
    assert sorted(s[:, 0]) == sorted(seg[:, 0])


@pytest.fixture(scope="module")
def cb():
    try:
        return repo.load_native()
    except ImportError as e:
        pytest.skip(f"_coverbal not importable: {e}")


@pytest.fixture(scope="module")
def model_path(cb, tmp_path_factory):
    """The bundled demo model if present, else a tiny model trained on a 20 s excerpt of a ZEGGS take (written
    to a temporary directory only)."""
    if os.path.exists(MODEL):
        return MODEL
    bvh = repo.shared_data("zeggs", "001_Neutral_0.bvh")
    wav = repo.shared_data("zeggs", "001_Neutral_0.wav")
    if not (os.path.exists(bvh) and os.path.exists(wav)):
        pytest.skip(f"neither the demo model {MODEL} nor shared data {bvh} is available")
    import wave
    d = tmp_path_factory.mktemp("eval_model")
    motion = cb.read_bvh(bvh)
    frames = int(round(20.0 * motion.fps))
    motion.channels = np.ascontiguousarray(motion.channels[:frames])
    cb.write_bvh(str(d / "take.bvh"), motion)
    with wave.open(wav, "rb") as w_in, wave.open(str(d / "take.wav"), "wb") as w_out:
        w_out.setparams(w_in.getparams())
        w_out.writeframes(w_in.readframes(int(20.0 * w_in.getframerate())))
    m = cb.train_model([(str(d / "take.bvh"), str(d / "take.wav"))],
                       gpdm=cb.GpdmConfig(latent_dim=4, inducing_points=40, lbfgs=cb.LbfgsParams(max_iterations=30)))
    m.save(str(d / "model.cvb"))
    return str(d / "model.cvb")


def test_replayed_synthesis_reproduces_generate(cb, model_path):
    model = cb.load_model(model_path)
    parts = B.PipelineParts(model)
    g = cb.generate(model, CLIP, fps=30.0, seed=7)
    syn = B.synthesize(cb, parts, g["labels"], seed=7)
    np.testing.assert_allclose(syn["latent"], g["latent"], atol=1e-12)
    Y = B.decode(cb, parts, syn, 30.0, g["motion"].frames)
    Yg, _ = cb.pose_vectors(g["motion"], list(model.pose_joints))
    np.testing.assert_allclose(Y, Yg, atol=1e-3)  # generate encodes to Euler channels: ~2e-4 rad round trip
    mask, windows = B.transition_windows(syn, model.fps, 30.0, g["motion"].frames)
    assert len(windows) > 0 and mask.any()
    # the random-selection variant chooses different segments for the same label track
    syn_r = B.synthesize(cb, parts, g["labels"], seed=7, segments=B.shuffled_segment_labels(parts.segments, 8))
    assert syn_r["chosen_segments"] != syn["chosen_segments"]


def test_both_decodings_reproduce_generate_and_the_default_plays_the_capture(cb, model_path):
    model = cb.load_model(model_path)
    parts = B.PipelineParts(model)
    assert cb.DECODINGS[0] == cb.GenerateOptions().decoding == "capture"
    assert np.asarray(model.training_poses).shape == (len(parts.latent), 3 * len(model.pose_joints))
    syn = B.synthesize(cb, parts, cb.generate(model, CLIP, fps=30.0, seed=3)["labels"], seed=3)
    for decoding in cb.DECODINGS:
        o = cb.GenerateOptions()
        o.decoding = decoding
        g = cb.generate(model, CLIP, seed=3, options=o)
        assert g["decoding"] == decoding and not g["warnings"]
        Yg, _ = cb.pose_vectors(g["motion"], list(model.pose_joints))
        np.testing.assert_allclose(B.decode(cb, parts, syn, 30.0, g["motion"].frames, decoding), Yg, atol=1e-3)
    with pytest.raises(ValueError, match="capture, gp-mean"):
        cb.GenerateOptions().decoding = "gp"


def test_join_generated_runs_keeps_known_frames_and_reproduces_a_line(cb):
    T = 20
    line = np.outer(np.arange(T), [0.1, -0.2]) + [1.0, 2.0]
    known = [t < 5 or t >= 15 for t in range(T)]
    mean = np.zeros((T, 2))
    wild = line.copy()
    wild[5:15] = 99.0  # rows of generated frames in known_poses are ignored
    for fps in (0.0, 15.0):  # without and with the Hermite blend: a line is its own Hermite
        out = np.asarray(cb.join_generated_runs(mean, line, known, fps))
        np.testing.assert_allclose(out, line, atol=1e-12)
        np.testing.assert_allclose(np.asarray(cb.join_generated_runs(mean, wild, known, fps)), line, atol=1e-12)


def test_join_generated_runs_blends_the_gp_run_with_the_hermite_of_the_captured_poses(cb):
    # A bent track: at fps > 0 a run with captured frames on both sides is (1 - w) H + w G, G the run without the
    # blend (fps 0), H the cubic Hermite of the captured poses (one-frame velocities), w = d / (1.6 s * fps).
    T, a, b = 20, 4, 15
    t = np.arange(T, dtype=float)
    track = np.stack([np.sin(0.4 * t), 0.05 * t * t, np.cos(0.3 * t)], axis=1)
    known = [i <= a or i >= b for i in range(T)]
    mean = np.stack([np.cos(0.7 * t), -0.1 * t, np.sin(1.1 * t)], axis=1)  # the GP's shape, unlike the track
    gp = np.asarray(cb.join_generated_runs(mean, track, known, 0.0))
    d = b - a
    u = (t[a + 1:b] - a) / d
    h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
    va, vb = track[a] - track[a - 1], track[b + 1] - track[b]
    hermite = (np.outer(h00, track[a]) + np.outer(h10, d * va) + np.outer(h01, track[b]) + np.outer(h11, d * vb))
    for fps in (15.0, 30.0):
        w = min(1.0, d / (1.6 * fps))
        out = np.asarray(cb.join_generated_runs(mean, track, known, fps))
        np.testing.assert_allclose(out[known], track[known], atol=1e-12)
        np.testing.assert_allclose(out[a + 1:b], (1 - w) * hermite + w * gp[a + 1:b], atol=1e-9)
        assert np.abs(out[a + 1:b] - gp[a + 1:b]).max() > 0.1  # the blend moved the run
    # A long span at a low rate keeps the GP's shape alone.
    np.testing.assert_allclose(np.asarray(cb.join_generated_runs(mean, track, known, 6.0)), gp, atol=1e-12)

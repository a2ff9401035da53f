# SPDX-License-Identifier: GPL-3.0-or-later
"""The end-to-end Python API on the bundled demo model: generate from a file and from samples, edited
labels, determinism, GIL release, cancellation, clean errors."""
import os
import threading

import numpy as np
import pytest

import _coverbal

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
MODEL = os.path.join(ROOT, "addon", "coverbal", "models", "demo.cvb")
CLIP = os.path.join(ROOT, "assets", "speech", "jfk.flac")


@pytest.fixture(scope="module")
def model():
    return _coverbal.load_model(MODEL)


def decode_flac(path):
    """Decodes with ffmpeg, independently of the module's own decoder."""
    import subprocess
    raw = subprocess.run(["ffmpeg", "-v", "error", "-i", path, "-f", "f32le", "-ac", "2", "-ar", "44100", "-"],
                         check=True, stdout=subprocess.PIPE).stdout
    return np.frombuffer(raw, dtype=np.float32).reshape(-1, 2)


def test_model_metadata(model):
    assert model.label_names == ["non-gesture", "gesture"]
    assert model.fps == 15.0
    assert model.has_speech_model
    assert "bvh_sha256" in model.provenance_json
    assert model.skeleton.frames == 1


def test_generate_file_length_rate_and_motion(model):
    g = _coverbal.generate(model, CLIP, fps=24.0, seed=0)
    motion = g["motion"]
    assert abs(motion.fps - 24.0) < 1e-6
    assert abs(motion.frames - 11.0 * 24) <= 1
    assert len(g["labels"]) == g["marginals"].shape[0]
    np.testing.assert_allclose(g["marginals"].sum(axis=1), 1.0, atol=1e-9)
    assert motion.channels.std(axis=0).max() > 1.0  # degrees: it moves
    assert 0.0 < g["labels"].mean() < 1.0


def test_generate_samples_matches_file(model):
    samples = decode_flac(CLIP)
    a = _coverbal.generate(model, CLIP, fps=30.0, seed=3)
    b = _coverbal.generate_samples(model, samples, 44100.0, fps=30.0, seed=3)
    agree = (a["labels"] == b["labels"]).mean()
    assert agree > 0.97, agree  # same audio through two decoders


def test_a_square_sample_array_is_refused_as_ambiguous(model):
    """docs/bad-input.md: [n][channels] or channel-first [channels][n] cannot be told apart in a square array."""
    for shape in [(2, 2), (3, 3), (2, 3)]:
        for call in (lambda a: _coverbal.generate_samples(model, a, 16000.0),
                     lambda a: _coverbal.compute_features_samples(a, 16000.0)):
            with pytest.raises(ValueError, match=r"has shape \(%d, %d\)" % shape):
                call(np.ones(shape))
    # a single mono sample frame is [1][1], and tall arrays of those channel counts are accepted
    _coverbal.compute_features_samples(np.zeros((1, 1)), 16000.0)
    _coverbal.compute_features_samples(np.zeros((1600, 2)), 16000.0)


def test_pose_settings_are_bound_and_a_model_says_its_own(model):
    o = _coverbal.TrainOptions(pose=_coverbal.PoseConfig(joints=["Hips"], up_axis=2, forward_axis=0))
    assert (o.pose.joints, o.pose.up_axis, o.pose.forward_axis) == (["Hips"], 2, 0)
    assert _coverbal.PoseConfig() == _coverbal.TrainOptions().pose  # the core's defaults, written once
    p = model.pose
    assert p.joints == model.pose_joints and (p.up_axis, p.forward_axis) == (1, 2)


def test_seed_is_deterministic(model):
    a = _coverbal.generate(model, CLIP, fps=30.0, seed=5)
    b = _coverbal.generate(model, CLIP, fps=30.0, seed=5)
    np.testing.assert_array_equal(a["motion"].channels, b["motion"].channels)


def test_edited_labels(model):
    labels = np.zeros(150, dtype=np.int32)
    labels[40:110] = 1
    g = _coverbal.generate_from_labels(model, labels.tolist(), fps=30.0)
    assert g["motion"].frames == 300
    lift = _coverbal.annotate(_coverbal.resample(g["motion"], 15.0))["lift"].max(axis=1)
    assert lift[55:95].mean() > lift[:30].mean() + 0.15
    with pytest.raises(ValueError):
        _coverbal.generate_from_labels(model, [0, 1, 7])


def test_threads_and_cancel(model):
    results = []
    threads = [threading.Thread(target=lambda: results.append(_coverbal.generate(model, CLIP)["labels"]))
               for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    np.testing.assert_array_equal(results[0], results[1])
    with pytest.raises(_coverbal.Cancelled):
        _coverbal.generate(model, CLIP, progress=lambda f, s: f < 0.2)


def test_errors_name_files(tmp_path):
    bad = tmp_path / "broken.cvb"
    bad.write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00{not json at all}")
    with pytest.raises(ValueError, match="broken.cvb"):
        _coverbal.load_model(str(bad))
    with pytest.raises(ValueError, match="missing.cvb"):
        _coverbal.load_model(str(tmp_path / "missing.cvb"))
    notaudio = tmp_path / "speech.wav"
    notaudio.write_text("hello")
    m = _coverbal.load_model(MODEL)
    with pytest.raises(ValueError, match="speech.wav"):
        _coverbal.generate(m, str(notaudio))


def test_beat_timing_through_the_python_api(model):
    assert model.annotation_scheme == "wrist-height"
    plain = _coverbal.generate(model, CLIP, fps=30.0, seed=2)
    timed = _coverbal.generate(model, CLIP, fps=30.0, seed=2, beat_timing=True)
    np.testing.assert_array_equal(plain["labels"], timed["labels"])
    assert plain["motion"].frames == timed["motion"].frames
    assert not np.array_equal(plain["motion"].channels, timed["motion"].channels)
    # From labels, the timing needs the speech; given it, the same result as from the file.
    samples = decode_flac(CLIP)
    with pytest.raises(ValueError):
        _coverbal.generate_from_labels(model, plain["labels"].tolist(), fps=30.0, beat_timing=True)
    again = _coverbal.generate_from_labels(model, plain["labels"].tolist(), duration_s=timed["duration_s"], fps=30.0,
                                           seed=2, beat_timing=True, audio_samples=samples, sample_rate=44100.0)
    assert again["motion"].frames == timed["motion"].frames
    # Another decoder, so not bit-identical; the re-timed motion stays close to the file's.
    assert np.abs(again["motion"].channels - timed["motion"].channels).mean() < 2.0


def swinging_arm_bvh(frames=60):
    """Right arm still for 20 frames, a fast 9 deg/frame swing for 13, then held up (15 fps, metres, Y up)."""
    arm = lambda side, x: (f"  JOINT {side}Arm\n  {{\n   OFFSET {x} 0 0\n   CHANNELS 3 Zrotation Yrotation Xrotation\n"
                           f"   JOINT {side}ForeArm\n   {{\n    OFFSET 0 -0.3 0\n    CHANNELS 3 Zrotation Yrotation Xrotation\n"
                           f"    JOINT {side}Hand\n    {{\n     OFFSET 0 -0.3 0\n     CHANNELS 3 Zrotation Yrotation Xrotation\n"
                           f"     End Site\n     {{\n      OFFSET 0 -0.1 0\n     }}\n    }}\n   }}\n  }}\n")
    text = ("HIERARCHY\nROOT Hips\n{\n OFFSET 0 1 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
            " JOINT Chest\n {\n  OFFSET 0 0.5 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n"
            + arm("Right", -0.2) + arm("Left", 0.2) + " }\n}\n" + f"MOTION\nFrames: {frames}\nFrame Time: 0.0666666667\n")
    for f in range(frames):
        angle = 0 if f < 20 else min(9.0 * (f - 19), 117.0)
        text += "0 0 0 0 0 0 0 0 0 " + str(-angle) + " 0 0" + " 0" * 15 + "\n"
    return _coverbal.parse_bvh(text, "swing.bvh")


def test_activity_annotation_from_python():
    motion = swinging_arm_bvh()
    a = _coverbal.annotate(motion, scheme="activity")
    labels = np.asarray(a["labels"])
    assert (labels[:18] == 0).all() and (labels[22:31] == 2).all() and (labels[37:] == 1).all(), labels
    assert a["wrist_speed"].shape == (60,)
    assert a["wrist_speed"][25] > 0.9 > a["wrist_speed"][5]
    with pytest.raises(ValueError):
        _coverbal.annotate(motion, scheme="speed")


def test_gesture_amount_moves_the_expected_share_as_documented(model):
    """gesture_amount a: the expected gesture share (mean marginal) goes from the model's own e0 to
    e0 + a (1 - e0) or e0 (1 + a) (crf/model.h); the Viterbi track follows monotonically."""
    own = _coverbal.generate(model, CLIP, seed=0)
    e0 = own["marginals"][:, 1].mean()
    shares = []
    for a in (-1.0, -0.5, 0.0, 0.5, 1.0):
        opts = _coverbal.GenerateOptions(gesture_amount=a)
        g = _coverbal.generate(model, CLIP, seed=0, options=opts) if a < 0 else \
            _coverbal.generate(model, CLIP, seed=0, gesture_amount=a)
        e = g["marginals"][:, 1].mean()
        if -1.0 < a < 1.0:
            target = e0 + a * (1 - e0) if a > 0 else e0 * (1 + a)
            assert abs(e - target) < 1e-4, (a, e, target)
        shares.append(g["labels"].mean())
    assert shares == sorted(shares), shares
    assert shares[0] < 0.05 and shares[-1] > 0.95, shares
    np.testing.assert_array_equal(_coverbal.generate(model, CLIP, seed=0, gesture_amount=0.0)["labels"], own["labels"])
    samples = decode_flac(CLIP)
    s = _coverbal.generate_samples(model, samples, 44100.0, seed=0, gesture_amount=0.5)
    assert s["labels"].mean() >= own["labels"].mean()
    for bad in (1.5, -2.0, float("nan")):
        with pytest.raises(ValueError, match="gesture amount must be a number from -1 to 1"):
            _coverbal.generate(model, CLIP, gesture_amount=bad)


def test_speech_labels_offline_and_as_a_stream(model):
    """speech_labels: the CRF's path over the whole recording, or the labels a fixed-lag stream decodes
    (crf/fixed_lag.h). A lag covering the recording is the offline path; a short one agrees almost everywhere
    on real speech (jfk.flac: 0.964 / 1.0 / 1.0 at 0 / 2 / 8 frames, scripts/evaluate_streaming.py)."""
    offline = np.asarray(_coverbal.speech_labels(model, CLIP))
    info = _coverbal.audio_file_info(CLIP)
    assert len(offline) == round(info["frames"] / info["sample_rate"] * model.fps)
    np.testing.assert_array_equal(offline, _coverbal.generate(model, CLIP, seed=0)["labels"][:len(offline)])
    np.testing.assert_array_equal(_coverbal.speech_labels(model, CLIP, lag=len(offline)), offline)
    np.testing.assert_array_equal(_coverbal.speech_labels(model, CLIP, lag=2**31 - 1), offline)  # memory bounded by T
    agreement = [float(np.mean(np.asarray(_coverbal.speech_labels(model, CLIP, lag=lag)) == offline))
                 for lag in (0, 2, 8)]
    assert agreement[0] < 1.0, agreement  # a lag of 0 does change frames: the comparison can see it
    assert agreement[1] >= 0.97 and agreement[2] >= 0.99, agreement
    with pytest.raises(ValueError, match="lag must be >= 0 frames, not -1"):
        _coverbal.speech_labels(model, CLIP, lag=-1)


def test_stream_speech_labels_the_whole_chain_causal(model, tmp_path):
    """stream_speech_labels: causal features, causal CRF inputs and the fixed-lag decoder, the labels a
    microphone would give (model/stream_labels.h); its latency adds up the lags; bad input is named."""
    offline = np.asarray(_coverbal.speech_labels(model, CLIP))
    assert _coverbal.STREAM_PRESETS == ["default", "low"]
    got = _coverbal.stream_speech_labels(model, CLIP)
    assert got["latency_s"] <= 0.400  # the default preset keeps the live budget
    low = _coverbal.stream_speech_labels(model, CLIP, preset="low")
    assert low["latency_s"] <= 0.250 and low["latency_s"] < got["latency_s"]
    with pytest.raises(ValueError, match="unknown stream preset 'fast'"):
        _coverbal.stream_speech_labels(model, CLIP, preset="fast")
    assert len(got["labels"]) == len(offline) == len(got["speaking"])
    assert set(got["speaking"]) <= {0, 1} and 0 < sum(got["speaking"]) < len(offline)
    decided = np.asarray(got["decided_at"]) / model.features.analysis_rate
    assert np.all(np.diff(decided) >= 0) and np.all(decided <= np.arange(len(offline)) / model.fps + got["latency_s"] + 0.0101)  # 10 ms pushes
    agreement = float(np.mean(np.asarray(got["labels"]) == offline))
    assert 0.85 < agreement < 1.0, agreement  # 0.933 on jfk.flac when measured (scripts/evaluate_streaming.py)
    # The default preset's switch penalty: without it, more label runs (9 against offline's 6; 8 with it).
    free = np.asarray(_coverbal.stream_speech_labels(model, CLIP, switch_penalty=0.0)["labels"])
    runs = lambda labels: 1 + int(np.sum(labels[1:] != labels[:-1]))  # noqa: E731
    assert runs(np.asarray(got["labels"])) < runs(free)
    with pytest.raises(ValueError, match="switch penalty must be finite and >= 0"):
        _coverbal.stream_speech_labels(model, CLIP, switch_penalty=-1.0)
    longer = _coverbal.stream_speech_labels(model, CLIP, activity_lag=25, crf_lag=4)
    assert abs(longer["latency_s"] - got["latency_s"] - (0.13 + 2 / model.fps)) < 1e-9  # default: 12 frames, 2
    # Waiting for the observation window's two rows ahead (the default waits for none): 2 frames later, closer to
    # offline on this clip.
    later = _coverbal.stream_speech_labels(model, CLIP, observation_ahead=-1, switch_penalty=0.0)
    assert abs(later["latency_s"] - got["latency_s"] - 2 / model.fps) < 1e-9
    assert np.mean(free == offline) < float(np.mean(np.asarray(later["labels"]) == offline)) < 1.0  # 0.891, 0.915
    with pytest.raises(ValueError, match="observation_ahead must be >= 0"):
        _coverbal.stream_speech_labels(model, CLIP, observation_ahead=-2)
    with pytest.raises(_coverbal.InputError, match="missing.wav"):
        _coverbal.stream_speech_labels(model, str(tmp_path / "missing.wav"))
    empty = tmp_path / "empty.wav"
    empty.write_bytes(b"")
    with pytest.raises(_coverbal.InputError, match="empty.wav"):
        _coverbal.stream_speech_labels(model, str(empty))
    with pytest.raises(ValueError, match="lags must be in"):
        _coverbal.stream_speech_labels(model, CLIP, pitch_lag=-1)
    with pytest.raises(ValueError, match="CRF lag must be >= 0"):
        _coverbal.stream_speech_labels(model, CLIP, crf_lag=-1)


def stream_all(session, samples, rate, chunk):
    parts = [session.push(samples[i:i + chunk], rate) for i in range(0, len(samples), chunk)] + [session.flush()]
    return {k: np.concatenate([p[k] for p in parts]) for k in ("poses", "frames", "labels", "decided_s")}


def test_stream_session_speech_in_poses_out(model):
    """StreamSession (stream/session.h): stereo 44.1 kHz pushed as it would arrive; poses at 30 fps, final, each
    leaving within latency_s of its time; the same for any push size and in two threads at once; a Motion from
    them; bad input named, the session going on."""
    audio = decode_flac(CLIP)
    session = _coverbal.StreamSession(model)
    assert session.fps == 30 and session.decoding == "capture" and session.warnings == []
    assert session.dimension == 3 * len(model.pose_joints)
    got = stream_all(session, audio, 44100, 441)
    n = len(got["frames"])
    assert got["poses"].shape == (n, session.dimension) and np.all(np.isfinite(got["poses"]))
    assert abs(n - len(audio) / 44100 * 30) <= 3
    np.testing.assert_array_equal(got["frames"], np.arange(n))
    assert np.all(np.diff(got["decided_s"]) >= 0)
    late = got["decided_s"] - got["frames"] / 30  # decided_s counts whole 10 ms pushes
    assert late.max() <= session.latency_s + 0.01 + 1e-9 and late.max() > session.latency_s - 0.03, (late.max(), session.latency_s)
    assert session.latency_s <= 0.400 and session.label_latency_s < session.latency_s
    assert set(np.unique(got["labels"])) == {0, 1}
    counts = session.counts
    assert counts["transitions"] > 3 and counts["frames"] == abs(counts["frames"])
    # Any push size, and two sessions in two threads (the GIL is released in push), give the same poses.
    results = {}
    threads = [threading.Thread(target=lambda c=c: results.__setitem__(c, stream_all(
        _coverbal.StreamSession(model), audio, 44100, c))) for c in (4410, 1000)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for c, r in results.items():
        np.testing.assert_array_equal(r["poses"], got["poses"], err_msg=str(c))
    motion = _coverbal.motion_from_poses(model, got["poses"], 30.0)
    assert motion.frames == n
    more = stream_all(_coverbal.StreamSession(model, gesture_amount=0.6), audio, 44100, 441)
    assert np.mean(more["labels"] > 0) > np.mean(got["labels"] > 0) + 0.05  # a running bias: 1.0 vs 0.73 measured
    with pytest.raises(ValueError, match="gesture amount"):
        _coverbal.StreamSession(model, gesture_amount=1.5)
    low = _coverbal.StreamSession(model, preset="low", fps=24.0, seed=3)
    assert low.latency_s <= 0.25 + 0.5 / model.fps and low.fps == 24.0
    with pytest.raises(ValueError, match="unknown stream preset 'fast'"):
        _coverbal.StreamSession(model, preset="fast")
    with pytest.raises(ValueError, match="unknown decoding"):
        _coverbal.StreamSession(model, decoding="nearest")
    s = _coverbal.StreamSession(model)
    s.push(audio[:4410], 44100)
    with pytest.raises(ValueError, match="flush"):
        s.push(audio[:4410], 48000)
    bad = audio[:4410].copy()
    bad[100, 1] = np.nan
    with pytest.raises(_coverbal.InputError, match="samples: sample 4510 \\(channel 1\\) is NaN"):
        s.push(bad, 44100)
    s.push(audio[4410:8820], 44100)
    assert len(s.flush()["frames"]) > 0
    with pytest.raises(ValueError, match="columns"):
        _coverbal.motion_from_poses(model, got["poses"][:, :5], 30.0)

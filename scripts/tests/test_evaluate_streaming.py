# SPDX-License-Identifier: GPL-3.0-or-later
"""scripts/evaluate_streaming.py: the table of fixed-lag against offline labels, on the speech it finds."""
import json
import os

import evaluate_streaming
import repo


def test_table_rows_and_a_covering_lag(tmp_path, monkeypatch):
    clip = os.path.join(repo.ASSETS, "speech", "jfk.flac")
    monkeypatch.setattr(evaluate_streaming, "speech_files", lambda: [clip])
    assert evaluate_streaming.main(["--out", str(tmp_path), "--lags", "0,1000"]) == 0
    rows = json.load(open(tmp_path / "streaming_crf.json"))
    assert [r["lag"] for r in rows] == [0, 1000]
    covering = rows[1]
    assert covering["agreement"] == 1.0 and covering["share_stream"] == covering["share_offline"]
    assert covering["runs_stream"] == covering["runs_offline"]
    assert 0.9 < rows[0]["agreement"] < 1.0  # lag 0 changes a few frames of jfk.flac (0.964 when measured)
    table = open(tmp_path / "streaming_crf.md").read()
    assert table.count("| jfk.flac |") == 2


def test_runs_counts_label_runs():
    assert evaluate_streaming.runs([]) == 0
    assert evaluate_streaming.runs([1, 1, 0, 0, 1]) == 3


def test_the_streamed_chain_table(tmp_path, monkeypatch):
    clip = os.path.join(repo.ASSETS, "speech", "jfk.flac")
    monkeypatch.setattr(evaluate_streaming, "speech_files", lambda: [clip])
    monkeypatch.setattr(evaluate_streaming, "CHAIN", [(5, 0, 0.0, 0, -1, 0.0), (5, 15, 0.3, 2, -1, 0.0),
                                                         (5, 15, 0.3, 2, 0, 0.0)])
    assert evaluate_streaming.main(["--out", str(tmp_path), "--lags", "2"]) == 0
    chain = json.load(open(tmp_path / "streaming_chain.json"))
    assert [(r["pitch_lag"], r["activity_lag"], r["crf_lag"]) for r in chain] == [(5, 0, 0), (5, 15, 2), (5, 15, 2)]
    # Latency grows with the lags: 10 ms per analysis frame of activity lag, 1 / fps per CRF frame (15 fps).
    assert abs(chain[1]["latency_s"] - chain[0]["latency_s"] - (0.15 + 2 / 15)) < 1e-9
    # Causal features and inputs move labels; the lags win most of them back: 0.915 on jfk.flac when measured
    # with the 0.52 s setting, 0.630 with no activity or CRF lag.
    assert all(r["frames"] == 165 for r in chain)
    assert 0.9 < chain[1]["agreement"] < 1.0
    assert chain[0]["agreement"] < chain[1]["agreement"]
    # Not waiting for the observation window's rows ahead (2 at 15 fps) saves 2 frames.
    assert abs(chain[1]["latency_s"] - chain[2]["latency_s"] - 2 / 15) < 1e-9
    assert open(tmp_path / "streaming_chain.md").read().count("| jfk.flac |") == 3
    # The stream's speaking flags against offline speech activity (0.891 on jfk.flac with 120-150 ms of activity
    # lag when measured); with no activity lag a pause's start cannot be told from a dip, so they agree less.
    assert 0.8 < chain[1]["speaking_agreement"] <= 1.0
    assert chain[0]["speaking_agreement"] < chain[1]["speaking_agreement"]


def test_the_chain_table_measures_the_presets():
    # The docs read the chain table's first row as the low preset and its fifth as the default one: the settings
    # written there must be the core's presets (the labels and latency of each, on the bundled clip).
    cb = repo.load_native()
    model = cb.load_model(repo.DEMO_MODEL)
    clip = os.path.join(repo.ASSETS, "speech", "jfk.flac")
    for preset, row in (("low", evaluate_streaming.CHAIN[0]), ("default", evaluate_streaming.CHAIN[4])):
        pitch_lag, activity_lag, hold, crf_lag, ahead, penalty = row
        other = "default" if preset == "low" else "low"
        written = cb.stream_speech_labels(model, clip, preset=other, pitch_lag=pitch_lag, activity_lag=activity_lag,
                                          gap_hold_s=hold, crf_lag=crf_lag, observation_ahead=ahead,
                                          switch_penalty=penalty)
        core = cb.stream_speech_labels(model, clip, preset=preset)
        assert written["labels"] == core["labels"] and written["latency_s"] == core["latency_s"], preset


def test_the_live_motion_table(tmp_path, monkeypatch):
    clip = os.path.join(repo.ASSETS, "speech", "jfk.flac")
    monkeypatch.setattr(evaluate_streaming, "speech_files", lambda: [clip])
    monkeypatch.setattr(evaluate_streaming, "OFFLINE_SEEDS", (0, 1))
    assert evaluate_streaming.main(["--out", str(tmp_path), "--lags", "2", "--chain", "none"]) == 0
    rows = json.load(open(tmp_path / "streaming_motion.json"))
    assert [r["system"] for r in rows] == ["offline (2 seeds)", "stream default (2 seeds)", "stream low (2 seeds)"]
    offline, default, low = rows
    assert all(offline[k + "_ratio"] == 1.0 for k in evaluate_streaming.SMOOTHNESS)
    for r in (default, low):
        # Poses leave within the session's latency (10 ms pushes), inside each preset's budget at 30 fps.
        assert r["latest_s"] <= r["latency_s"] + 0.0101
        assert r["latency_s"] <= (0.400 if r is default else 0.250)
        # Speed and jerk of the same order as offline (0.95 and 0.89 for the default preset when measured).
        assert 0.5 < r["wrist_speed_ratio"] < 2 and 0.5 < r["jerk_ratio"] < 2, r
        lo, hi = (float(x) for x in r["jerk_band"].split("-"))
        assert lo <= r["jerk_ratio"] <= hi
    assert open(tmp_path / "streaming_motion.md").read().count("| jfk.flac |") == 3


def test_held_out_motion_is_skipped_saying_so_without_zeggs_takes(tmp_path, monkeypatch, capsys):
    clip = os.path.join(repo.ASSETS, "speech", "jfk.flac")
    monkeypatch.setattr(evaluate_streaming, "speech_files", lambda: [clip])
    empty = tmp_path / "no-data"
    empty.mkdir()
    monkeypatch.setattr(evaluate_streaming.repo, "shared_data", lambda *parts: str(empty))
    assert evaluate_streaming.main(["--out", str(tmp_path / "out"), "--lags", "0", "--chain", "none",
                                    "--motion", "none", "--held-out"]) == 0
    assert "--held-out skipped: no ZEGGS takes" in capsys.readouterr().err
    assert not (tmp_path / "out" / "streaming_motion_held_out.md").exists()

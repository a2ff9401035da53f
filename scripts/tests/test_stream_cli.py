# SPDX-License-Identifier: GPL-3.0-or-later
"""`coverbal stream` end to end: raw samples piped in as arecord or ffmpeg write them, poses out as JSON lines (the
same frame indices, labels and decision times as the Python StreamSession on the same samples) and as VMC over OSC/UDP, received by a real
OSC receiver (liblo's oscdump) with the bones named through the bone map; bad arguments refused by name."""
import json
import os
import re
import subprocess

import numpy as np
import pytest

import repo
from osc_support import OscDump

SPEECH = os.path.join(repo.ASSETS, "speech", "jfk.flac")
VMC_BONES = {"Hips", "Spine", "Chest", "UpperChest", "RightShoulder", "RightUpperArm", "RightLowerArm", "RightHand",
             "LeftShoulder", "LeftUpperArm", "LeftLowerArm", "LeftHand"}


def coverbal():
    path = os.path.join(repo.module_dir(), "coverbal")
    if not os.access(path, os.X_OK):
        pytest.skip("no coverbal binary at %s: build it with scripts/setup.sh" % path)
    return path


@pytest.fixture(scope="module")
def speech_s16(tmp_path_factory):
    """jfk.flac as raw 16 kHz mono s16le, decoded by ffmpeg (as a user's pipe would)."""
    raw = subprocess.run(["ffmpeg", "-v", "error", "-i", SPEECH, "-f", "s16le", "-ac", "1", "-ar", "16000", "-"],
                         check=True, stdout=subprocess.PIPE, timeout=120).stdout
    return raw


def stream(args, data, timeout=300):
    return subprocess.run([coverbal(), "stream", repo.DEMO_MODEL] + args, input=data, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, timeout=timeout)


def test_json_lines_from_a_pipe_match_the_python_session(speech_s16):
    proc = stream([], speech_s16)
    assert proc.returncode == 0, proc.stderr.decode()
    lines = [json.loads(line) for line in proc.stdout.decode().splitlines()]
    assert "latency 0.39" in proc.stderr.decode()
    assert [f["frame"] for f in lines] == list(range(len(lines)))
    assert abs(len(lines) - len(speech_s16) / 2 / 16000 * 30) <= 3
    cb = repo.load_native()
    model = cb.load_model(repo.DEMO_MODEL)
    assert set(lines[0]["bones"]) == set(model.pose_joints)  # the skeleton map by default
    for f in lines[::25]:
        for name, v in f["bones"].items():
            assert len(v) == 7 and abs(np.linalg.norm(v[3:]) - 1) < 1e-6, (name, v)
    # The Python session on the same samples gives the same frames and labels, and decisions as late.
    samples = np.frombuffer(speech_s16, dtype="<i2").astype(np.float32) / 32768
    session = cb.StreamSession(model)
    parts = [session.push(samples[i:i + 160], 16000) for i in range(0, len(samples), 160)] + [session.flush()]
    labels = np.concatenate([p["labels"] for p in parts])
    np.testing.assert_array_equal([f["label"] for f in lines], labels)
    decided = np.concatenate([p["decided_s"] for p in parts])
    np.testing.assert_allclose([f["decided_s"] for f in lines], decided, atol=1e-6)


def test_bad_samples_are_read_as_silence_and_the_stream_goes_on(speech_s16):
    x = np.frombuffer(speech_s16[:2 * 16000 * 2], dtype="<i2").astype("<f4") / 32768
    x[5000] = np.nan
    proc = stream(["--format", "f32le"], x.tobytes())
    assert proc.returncode == 0, proc.stderr.decode()
    assert "sample 5000 is NaN" in proc.stderr.decode() and "read as silence" in proc.stderr.decode()
    assert abs(len(proc.stdout.decode().splitlines()) - 2 * 30) <= 3


def test_audio_out_is_the_input_delayed_as_paced_poses_are(speech_s16, tmp_path):
    """--audio-out: what a TTS player plays so that sound and motion line up: the send delay's worth of silence (the
    latency and the core's margin for compute, or --margin-ms), then the samples exactly as they came in."""
    clip = speech_s16[:2 * 16000 * 2]
    cb = repo.load_native()
    for margin_ms in (None, 0, 20):
        out = tmp_path / "delayed.raw"
        proc = stream(["--audio-out", str(out)] + ([] if margin_ms is None else ["--margin-ms", str(margin_ms)]), clip)
        assert proc.returncode == 0, proc.stderr.decode()
        said = re.search(r"latency ([0-9.]+) s; paced poses leave ([0-9.]+) s after", proc.stderr.decode())
        latency, delay = float(said.group(1)), float(said.group(2))
        margin = cb.SEND_MARGIN_S if margin_ms is None else margin_ms / 1000
        assert abs(latency - 0.391) < 5e-4 and abs(delay - (latency + margin)) < 1e-5, (latency, delay, margin)
        got = np.frombuffer(out.read_bytes(), dtype="<i2")
        silence = int(round(delay * 16000))
        np.testing.assert_array_equal(got[:silence], 0)
        np.testing.assert_array_equal(got[silence:], np.frombuffer(clip, dtype="<i2"))
    session = cb.StreamSession(cb.load_model(repo.DEMO_MODEL))
    session.push(np.zeros(160, dtype=np.float32), 16000)
    assert session.send_delay_s == session.latency_s + cb.SEND_MARGIN_S and cb.SEND_MARGIN_S > 0
    proc = stream(["--margin-ms", "-1"], clip)
    assert proc.returncode == 2 and "--margin-ms must be in [0, 1000]" in proc.stderr.decode()
    proc = stream(["--audio-out", "-"], clip)  # would mix with the JSON lines
    assert proc.returncode == 2 and "would mix" in proc.stderr.decode()


def test_paced_output_says_its_slowest_push_against_the_margin(speech_s16):
    """--pace on live input reports the longest a push took next to the margin for compute, and warns when a push
    outlasted it (with no margin at all, any push does)."""
    clip = speech_s16[:2 * 16000 * 1]
    for margin_ms, warned in (("0", True), ("1000", False)):
        proc = stream(["--pace", "--margin-ms", margin_ms], clip)
        assert proc.returncode == 0, proc.stderr.decode()
        err = proc.stderr.decode()
        took = re.search(r"the slowest push took ([0-9.]+) ms \(margin ([0-9.]+) ms\)", err)
        assert took and float(took.group(2)) == float(margin_ms), err
        assert float(took.group(1)) > 0
        assert ("a push took longer than the margin" in err) == warned, err


def test_raw_input_that_ends_inside_a_sample_frame_is_said(speech_s16):
    proc = stream(["--format", "s16le", "--channels", "2"], speech_s16[:16001 * 4 + 3])
    assert proc.returncode == 0, proc.stderr.decode()
    assert "ended inside a sample frame (3 bytes left out)" in proc.stderr.decode()


def test_vmc_over_osc_reaches_a_real_receiver_with_the_bone_map(speech_s16, tmp_path):
    if "not in this build" in subprocess.run([coverbal(), "stream", "--help"], stdout=subprocess.PIPE,
                                             universal_newlines=True, timeout=60).stdout:
        pytest.skip("this coverbal was built without liblo (no OSC output)")
    clip = speech_s16[:2 * 16000 * 3]  # 3 s
    dump = OscDump()
    try:
        proc = stream(["--out", "vmc://127.0.0.1:%d" % dump.port], clip)
        assert proc.returncode == 0, proc.stderr.decode()
        frames = len(stream([], clip).stdout.decode().splitlines())
        assert frames > 80
        # Every frame is a bundle: OK, time, root, then the bones; the last frame's time closes the wait.
        last = "/VMC/Ext/T f %.6f" % ((frames - 1) / 30)
        got = dump.until(lambda line: line.endswith(last))
        got += dump.until(lambda line: "LeftHand" in line)
        bones = [line.split()[3].strip('"') for line in got if "/VMC/Ext/Bone/Pos" in line]
        assert set(bones) == VMC_BONES
        assert len(bones) == frames * len(VMC_BONES)
        assert sum("/VMC/Ext/T " in line for line in got) == frames
        sample = next(line for line in got if '"RightUpperArm"' in line).split()
        assert sample[2] == "sfffffff" and len(sample) == 4 + 7
        # A bone map file: only its bones, under its names.
        mapping = tmp_path / "map.txt"
        mapping.write_text("# joint  name sent\nRightArm  R_UpperArm\nRightForeArm=R_LowerArm\n")
        proc = stream(["--out", "vmc://127.0.0.1:%d" % dump.port, "--bone-map", str(mapping)], clip[:2 * 16000])
        assert proc.returncode == 0, proc.stderr.decode()
        n = len(stream([], clip[:2 * 16000]).stdout.decode().splitlines())
        got = dump.until(lambda line: line.endswith("/VMC/Ext/T f %.6f" % ((n - 1) / 30)))
        got += dump.until(lambda line: "R_LowerArm" in line)
        names = {line.split()[3].strip('"') for line in got if "/VMC/Ext/Bone/Pos" in line}
        assert names == {"R_UpperArm", "R_LowerArm"}
    finally:
        dump.close()


def test_bad_arguments_are_named(speech_s16, tmp_path):
    for args, code, text in [(["--out", "vmc://127.0.0.1"], 2, "expected vmc://HOST:PORT"),
                             (["--out", "osc://host:port"], 2, "the port must be a number"),
                             (["--format", "s24"], 2, "--format must be s16le or f32le"),
                             (["--preset", "fast"], 2, "unknown stream preset 'fast'"),
                             (["--rate", "0"], 2, "--rate must be > 0"),
                             (["--gesture-amount", "3"], 2, "gesture amount must be a number from -1 to 1"),
                             (["--bone-map", str(tmp_path / "none.txt")], 1, "none.txt"),
                             (["--input", str(tmp_path / "missing.wav")], 1, "missing.wav")]:
        proc = stream(args, speech_s16[:3200])
        assert proc.returncode == code, (args, proc.stderr.decode())
        assert text in proc.stderr.decode(), (args, proc.stderr.decode())
    proc = subprocess.run([coverbal(), "stream", str(tmp_path / "nomodel.cvb")], input=b"", stderr=subprocess.PIPE,
                          timeout=60)
    assert proc.returncode == 1 and "nomodel.cvb" in proc.stderr.decode()


def test_a_sound_device_as_input(speech_s16, tmp_path):
    """--input device:NAME through PortAudio: an ALSA capture device that plays a raw file (the `file` plugin on a
    `null` slave, defined in a temporary HOME's .asoundrc, so the machine's own sound setup is not touched). The
    poses equal those of the same samples piped into standard input."""
    help_text = subprocess.run([coverbal(), "stream", "--help"], stdout=subprocess.PIPE, universal_newlines=True,
                               timeout=60).stdout
    if "no PortAudio" in help_text:
        pytest.skip("this coverbal was built without PortAudio (no sound-device input)")
    clip = speech_s16[:2 * 16000 * 4]
    raw = tmp_path / "speech.raw"
    raw.write_bytes(clip + bytes(2 * 16000 * 2))  # the device goes on after the file: 2 s of silence to spare
    home = tmp_path / "home"
    home.mkdir()
    muted = tmp_path / "muted.raw"
    muted.write_bytes(bytes(2 * 16000 * 3))  # a muted microphone: only zeros
    (home / ".asoundrc").write_text("".join(
        'pcm.%s {\n  type file\n  slave.pcm "null"\n  file "/dev/null"\n  infile "%s"\n  format "raw"\n}\n'
        % (name, path) for name, path in (("coverbal_speech", raw), ("coverbal_muted", muted))))
    env = dict(os.environ, HOME=str(home))
    listed = subprocess.run([coverbal(), "stream", repo.DEMO_MODEL, "--list-devices"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, universal_newlines=True, timeout=120)
    if listed.returncode != 0 or "coverbal_speech" not in listed.stdout:
        pytest.skip("no ALSA capture device could be made here (PortAudio lists: %s; %s)"
                    % (listed.stdout.strip() or "nothing", listed.stderr.strip().splitlines()[-1:] or ""))
    proc = subprocess.run([coverbal(), "stream", repo.DEMO_MODEL, "--input", "device:coverbal_speech", "--rate",
                           "16000", "--seconds", "4"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr.decode()[-2000:]
    assert "device 'coverbal_speech'" in proc.stderr.decode()
    assert "digital silence" not in proc.stderr.decode()
    piped = stream(["--seconds", "4"], clip)
    assert piped.returncode == 0, piped.stderr.decode()
    got = [json.loads(line) for line in proc.stdout.decode().splitlines()]
    want = [json.loads(line) for line in piped.stdout.decode().splitlines()]
    assert len(got) == len(want) > 100
    assert [f["label"] for f in got] == [f["label"] for f in want]
    assert [f["bones"] for f in got] == [f["bones"] for f in want]
    proc = subprocess.run([coverbal(), "stream", repo.DEMO_MODEL, "--input", "device:no_such_device"], env=env,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, universal_newlines=True, timeout=120)
    assert proc.returncode == 1 and "no such input device" in proc.stderr and "coverbal_speech" in proc.stderr
    # A device giving only zeros is said to be silent, once, naming it (and the stream goes on).
    proc = subprocess.run([coverbal(), "stream", repo.DEMO_MODEL, "--input", "device:coverbal_muted", "--rate",
                           "16000", "--seconds", "2"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          universal_newlines=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    warned = [l for l in proc.stderr.splitlines() if "digital silence" in l]
    assert len(warned) == 1 and "'coverbal_muted'" in warned[0], proc.stderr
    assert len(proc.stdout.splitlines()) > 40  # still posed (at rest)

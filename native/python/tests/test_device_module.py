# SPDX-License-Identifier: GPL-3.0-or-later
"""Sound devices from Python (device/sound_input.h): input_devices() and SoundInput read an ALSA capture device made
for the test (the `file` plugin on a `null` slave, in a temporary HOME's .asoundrc, so the machine's own sound setup
is not touched), sample for sample what the device plays; closing, unknown devices and a PortAudio that cannot be
loaded give clear errors. Each case runs in its own Python, whose ALSA reads that HOME's configuration."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

import _coverbal

MODULE_DIR = os.path.dirname(os.path.abspath(_coverbal.__file__))

READER = r"""
import json, sys
import numpy as np
import _coverbal as cb
out = {"devices": [d["name"] for d in cb.input_devices()]}
with cb.SoundInput(sys.argv[1], 16000, 1) as mic:
    out["name"] = mic.name
    parts, said = [], []
    for _ in range(int(sys.argv[2])):
        parts.append(mic.read(160))
        said.append(mic.silence_warning)
    out["first_silence"] = next((i for i, w in enumerate(said) if w), -1)
    out["silence"] = said[-1]
    out["shape"] = list(parts[0].shape)
    out["dtype"] = str(parts[0].dtype)
    out["overflows"] = mic.overflows
    np.save(sys.argv[3], np.concatenate(parts)[:, 0])
    mic.close()
    try:
        mic.read(160)
    except ValueError as e:
        out["after_close"] = str(e)
try:
    cb.SoundInput("no_such_device", 16000, 1)
except ValueError as e:  # InputError
    out["unknown"] = str(e)
print(json.dumps(out))
"""


def run(code, env, *args):
    return subprocess.run([sys.executable, "-c", code] + [str(a) for a in args], env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, universal_newlines=True, timeout=300)


def read_device(tmp_path, played, reads):
    """READER's output on a capture device playing the 16-bit samples `played` (then silence), `reads` reads of 160."""
    if not _coverbal.SOUND_INPUT_BUILT:
        pytest.skip("this module was built without PortAudio (no sound-device input)")
    raw = tmp_path / "played.raw"
    raw.write_bytes(played.astype("<i2").tobytes())
    home = tmp_path / "home"
    home.mkdir()
    (home / ".asoundrc").write_text('pcm.coverbal_test_mic {\n  type file\n  slave.pcm "null"\n  file "/dev/null"\n'
                                    '  infile "%s"\n  format "raw"\n}\n' % raw)
    env = dict(os.environ, HOME=str(home), PYTHONPATH=MODULE_DIR + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = run(READER, env, "coverbal_test_mic", reads, tmp_path / "read.npy")
    if proc.returncode != 0 and "coverbal_test_mic" not in proc.stdout + proc.stderr:
        pytest.skip("no ALSA capture device could be made here: %s" % proc.stderr.strip().splitlines()[-1:])
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_a_device_reads_what_it_plays(tmp_path):
    rng = np.random.default_rng(7)
    played = np.round(rng.uniform(-20000, 20000, 16000))  # 1 s of samples, then silence
    out = read_device(tmp_path, np.concatenate([played, np.zeros(16000)]), 120)
    assert "coverbal_test_mic" in out["devices"] and out["name"] == "coverbal_test_mic"
    assert out["shape"] == [160, 1] and out["dtype"] == "float32"
    assert isinstance(out["overflows"], int)
    got = np.load(tmp_path / "read.npy")
    assert len(got) == 120 * 160
    np.testing.assert_array_equal(got[:16000], played.astype(np.float32) / 32768)  # exactly the 16-bit samples
    assert not np.any(got[16000:])
    assert "after close" in out["after_close"]
    assert "no such input device" in out["unknown"] and "coverbal_test_mic" in out["unknown"]
    assert out["first_silence"] == -1  # a device that was heard is never taken for silent


def test_a_device_giving_only_zeros_is_said_to_be_silent(tmp_path):
    """A muted microphone, or one macOS keeps from a program it did not allow, gives exact zeros: after
    SILENT_INPUT_S of them (and not before) SoundInput says so, naming the device and what to do."""
    out = read_device(tmp_path, np.zeros(32000), 150)
    assert _coverbal.SILENT_INPUT_S == 1.0
    assert out["first_silence"] == 99, out  # the read that completes the 16000th sample (1 s at 16 kHz)
    assert "'coverbal_test_mic'" in out["silence"] and "digital silence" in out["silence"]
    assert "Privacy & Security > Microphone" in out["silence"]
    # One sample that is not zero, after the silence, and the warning is gone for good.
    again = tmp_path / "again"
    again.mkdir()
    out = read_device(again, np.concatenate([np.zeros(16000 + 800), [1], np.zeros(16000)]), 150)
    assert out["first_silence"] == 99 and out["silence"] == "", out


def test_a_portaudio_that_cannot_be_loaded_says_what_to_install(tmp_path):
    if not _coverbal.SOUND_INPUT_BUILT or sys.platform != "linux":
        pytest.skip("PortAudio is loaded at run time only in the Linux build")
    env = dict(os.environ, COVERBAL_PORTAUDIO_LIBRARY=str(tmp_path / "libportaudio.so.2"),
               PYTHONPATH=MODULE_DIR + os.pathsep + os.environ.get("PYTHONPATH", ""))
    code = ("import _coverbal as cb\n"
            "for call in (cb.input_devices, lambda: cb.SoundInput()):\n"
            "    try:\n        call()\n    except RuntimeError as e:\n        print(e)\n")
    proc = run(code, env)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 2
    for line in lines:  # both calls, and the module itself imported fine
        assert "needs PortAudio" in line and "libportaudio2" in line and str(tmp_path) in line


def test_the_sound_libraries_probing_cards_keep_off_stderr():
    """Listing devices makes ALSA and JACK probe every card and server; on a machine without them each prints a few
    lines per probe. The Linux build silences their handlers unless COVERBAL_SOUND_MESSAGES is set."""
    if not _coverbal.SOUND_INPUT_BUILT or sys.platform != "linux":
        pytest.skip("PortAudio is loaded at run time only in the Linux build")
    env = dict(os.environ, PYTHONPATH=MODULE_DIR + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("COVERBAL_SOUND_MESSAGES", None)
    code = "import _coverbal as cb\ncb.input_devices()\ncb.input_devices()\n"
    quiet = run(code, env)
    loud = run(code, dict(env, COVERBAL_SOUND_MESSAGES="1"))
    assert quiet.returncode == 0 and loud.returncode == 0, quiet.stderr + loud.stderr
    for marker in ("ALSA lib", "jack server", "Cannot connect to server"):
        assert marker not in quiet.stderr, quiet.stderr[:2000]
    # Where the libraries have something to say (this machine's cards or servers missing), it is still theirs to say.
    if loud.stderr.strip():
        assert any(m in loud.stderr for m in ("ALSA lib", "jack", "Jack")), loud.stderr[:2000]

# SPDX-License-Identifier: GPL-3.0-or-later
"""scripts/render_preview.py (what scripts/demo.sh renders) at a tiny size on the first seconds of the bundled
clip: its preview.mp4 carries the speech at the level of the sound file (it used to switch the sequencer off to
hide the gesture track, and the soundtrack went with it: -91 dB), and its frames are the character, not the
track's green."""
import os
import shutil
import subprocess

import pytest

import farm_support as fs
import repo

SCRIPT = os.path.join(repo.SCRIPTS, "render_preview.py")
RIG = os.path.join(repo.ASSETS, "rigs", "genea_avatar.fbx")
SECONDS = 4.0


def volume_db(ffmpeg, path, seconds):
    out = subprocess.run([ffmpeg, "-nostdin", "-i", path, "-t", str(seconds), "-vn", "-af", "volumedetect", "-f",
                          "null", "-"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True,
                         timeout=300).stdout
    for line in out.splitlines():
        if "mean_volume:" in line:
            return float(line.split("mean_volume:")[1].split()[0])
    raise AssertionError("no volume measured in %s:\n%s" % (path, out[-2000:]))


def test_the_demo_preview_has_the_speech_and_shows_the_character(tmp_path):
    ffmpeg = shutil.which("ffmpeg")
    if not ffmpeg:
        pytest.skip("no ffmpeg (Debian package ffmpeg)")
    try:
        blender = fs.blender()
    except fs.Unavailable as e:
        pytest.skip(str(e))
    out = tmp_path / "preview"
    proc = subprocess.run([blender, "--background", "--factory-startup", "--python-exit-code", "1", "--python",
                           SCRIPT, "--", "--speech", fs.SPEECH, "--rig", RIG, "--out-dir", str(out), "--seconds",
                           str(SECONDS), "--resolution", "96", "72"], env=fs.hermetic_env(str(tmp_path / "env")),
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True,
                          errors="replace", timeout=900)
    assert proc.returncode == 0 and "Traceback" not in proc.stdout, proc.stdout[-4000:]
    video = out / "preview.mp4"
    assert video.exists(), proc.stdout[-2000:]
    heard, speech = volume_db(ffmpeg, str(video), SECONDS), volume_db(ffmpeg, fs.SPEECH, SECONDS)
    assert abs(heard - speech) < 3.0, "preview %.1f dB, the speech %.1f dB" % (heard, speech)
    # The picture: a frame from the middle of the video is the grey world with the character, not a green or
    # black frame of the gesture track.
    raw = subprocess.run([ffmpeg, "-nostdin", "-v", "error", "-ss", str(SECONDS / 2), "-i", str(video), "-frames:v",
                          "1", "-f", "rawvideo", "-pix_fmt", "rgb24", "-"], stdout=subprocess.PIPE, check=True,
                         timeout=300).stdout
    assert len(raw) == 96 * 72 * 3, len(raw)
    r, g, b = (sum(raw[i::3]) / (96 * 72) for i in range(3))
    assert abs(g - r) < 25 and abs(g - b) < 25 and 40 < g < 200, "frame colour %.0f %.0f %.0f" % (r, g, b)
    assert len(set(raw)) > 20, "a flat frame: no character"

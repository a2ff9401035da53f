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


@pytest.fixture
def tools():
    """(ffmpeg, blender), or the test is skipped saying which is missing."""
    ffmpeg = shutil.which("ffmpeg")
    if not ffmpeg:
        pytest.skip("no ffmpeg (Debian package ffmpeg)")
    try:
        return ffmpeg, fs.blender()
    except fs.Unavailable as e:
        pytest.skip(str(e))


def test_the_demo_preview_has_the_speech_and_shows_the_character(tmp_path, tools):
    ffmpeg, blender = tools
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


def test_the_real_take_stands_beside_the_generated_motion(tmp_path, tools):
    """--beside: a second character baked with a BVH of the training skeleton (here what `coverbal generate` wrote
    for the clip with another seed, standing in for a real take) stands to the right, both in the picture."""
    ffmpeg, blender = tools
    take = tmp_path / "take.bvh"
    subprocess.run([os.path.join(repo.module_dir(), "coverbal"), "generate", repo.DEMO_MODEL, fs.SPEECH, "-o",
                    str(take), "--fps", "30", "--seed", "7"], check=True, stdout=subprocess.DEVNULL, timeout=300)
    out = tmp_path / "beside"
    width, height = 128, 64
    proc = subprocess.run([blender, "--background", "--factory-startup", "--python-exit-code", "1", "--python",
                           SCRIPT, "--", "--speech", fs.SPEECH, "--rig", RIG, "--out-dir", str(out), "--seconds",
                           "1", "--resolution", str(width), str(height), "--beside", str(take)],
                          env=fs.hermetic_env(str(tmp_path / "env")), stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, universal_newlines=True, errors="replace", timeout=900)
    assert proc.returncode == 0 and "Traceback" not in proc.stdout, proc.stdout[-4000:]
    assert "baked the real take take.bvh beside it" in proc.stdout, proc.stdout[-2000:]
    raw = subprocess.run([ffmpeg, "-nostdin", "-v", "error", "-i", str(out / "preview.mp4"), "-frames:v", "1", "-f",
                          "rawvideo", "-pix_fmt", "gray", "-"], stdout=subprocess.PIPE, check=True, timeout=300).stdout
    assert len(raw) == width * height, len(raw)
    rows = [raw[y * width:(y + 1) * width] for y in range(height)]
    left = bytes(b for row in rows for b in row[:width // 2])
    right = bytes(b for row in rows for b in row[width // 2:])
    world = max(set(raw), key=raw.count)  # the background's grey, the most common value
    for name, half in (("left (generated)", left), ("right (real take)", right)):
        other = sum(abs(b - world) > 12 for b in half) / len(half)
        assert other > 0.05, "the %s half is the background alone (%.3f of its pixels differ)" % (name, other)

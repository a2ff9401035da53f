# SPDX-License-Identifier: GPL-3.0-or-later
"""A corpus of bad and odd-but-valid user files, generated here, through the `coverbal` tool and the Python
module: every bad file gets a clear refusal naming the file (exit 1, an InputError in Python; never a crash,
a signal, a traceback or a hang), every odd-but-valid one is accepted (docs/bad-input.md)."""
import json
import math
import os
import shutil
import struct
import subprocess
import wave

import pytest

import repo

_coverbal = repo.load_native()
ROOT = repo.ROOT
TOOL = os.path.join(repo.module_dir(), "coverbal")
DEMO = repo.DEMO_MODEL
FFMPEG = shutil.which("ffmpeg")


def tone(seconds, rate=16000, amp=0.3, f=150.0):
    n = int(seconds * rate)
    return [amp * math.sin(2 * math.pi * f * i / rate) * (1 if (i / rate) % 1.0 < 0.6 else 0) for i in range(n)]


def wav_bytes(samples, rate=16000, channels=1, width=2):
    import io
    buf = io.BytesIO()
    with wave.open(buf, "wb") as w:
        w.setnchannels(channels)
        w.setsampwidth(width)
        w.setframerate(rate)
        scale = 2 ** (8 * width - 1) - 1
        fmt = {1: "b", 2: "<h", 4: "<i"}[width]
        frames = b"".join(struct.pack(fmt, int(max(-1, min(1, s)) * scale)) for s in samples for _ in range(channels))
        if width == 1:  # 8-bit WAV is unsigned
            frames = bytes((b + 128) & 0xff for b in frames)
        w.writeframes(frames)
    return buf.getvalue()


def riff(fmt_chunk, data, declared=None):
    body = b"WAVE" + b"fmt " + struct.pack("<I", len(fmt_chunk)) + fmt_chunk
    body += b"data" + struct.pack("<I", len(data) if declared is None else declared) + data
    return b"RIFF" + struct.pack("<I", len(body)) + body


def pcm_fmt(channels=1, rate=16000, bits=16):
    return struct.pack("<HHIIHH", 1, channels, rate, rate * channels * bits // 8, channels * bits // 8, bits)


BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT RightArm
  {
    OFFSET -10 40 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT RightHand
    {
      OFFSET -25 0 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET -5 0 0
      }
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0 0 0 0
0 90 0 0 0 0 10 0 0 0 0 0
0 90 0 0 0 0 20 0 0 0 0 0
"""


def with_checksum(container: bytes, edit):
    """The model container with its header edited by `edit(header)` and the checksum kept valid."""
    n = struct.unpack("<Q", container[:8])[0]
    header = json.loads(container[8:8 + n])
    edit(header)
    text = json.dumps(header).encode()
    return struct.pack("<Q", len(text)) + text + container[8 + n:]


def corpus(tmp):
    """(kind, name, bytes or None for 'a folder', expected verdict 'refuse'/'accept', what the message says)."""
    demo = open(DEMO, "rb").read()
    speech = tone(2.0)
    good_wav = wav_bytes(speech)
    items = [
        # audio, refused
        ("audio", "empty.wav", b"", "refuse", ""),
        ("audio", "text.wav", b"this is not audio at all\n" * 20, "refuse", "cannot read as audio"),
        ("audio", "random.flac", bytes((i * 7919 + 13) % 256 for i in range(5000)), "refuse", ""),
        ("audio", "header_only.wav", riff(pcm_fmt(), b""), "refuse", "no samples"),
        ("audio", "cut_header.wav", good_wav[:30], "refuse", ""),
        ("audio", "zero_channels.wav", riff(pcm_fmt(channels=0), b"\0" * 400), "refuse", ""),
        ("audio", "bvh_as.wav", BVH.encode(), "refuse", ""),
        ("audio", "model_as.ogg", demo[:4000], "refuse", ""),
        ("audio", "a_folder.wav", None, "refuse", ""),
        # audio, odd but valid
        ("audio", "silence.wav", wav_bytes([0.0] * 16000), "accept", ""),
        ("audio", "tiny.wav", wav_bytes(tone(0.05)), "accept", ""),
        ("audio", "8k.wav", wav_bytes(tone(1.5, rate=8000), rate=8000), "accept", ""),
        ("audio", "48k_stereo.wav", wav_bytes(tone(1.0, rate=48000), rate=48000, channels=2), "accept", ""),
        ("audio", "8bit.wav", wav_bytes(speech, width=1), "accept", ""),
        ("audio", "32bit.wav", wav_bytes(speech, width=4), "accept", ""),
        ("audio", "truncated_data.wav", riff(pcm_fmt(), good_wav[44:44 + 16000], declared=64000), "accept",
         "shorter than the file's header says"),
        ("audio", "UPPER CASE ä.WAV", good_wav, "accept", ""),
        ("audio", "clipped_dc.wav", wav_bytes([min(1.0, s * 5 + 0.2) for s in speech]), "accept", ""),
    ]
    if FFMPEG:
        src = os.path.join(tmp, "src.wav")
        open(src, "wb").write(good_wav)
        for name, opts in (("coded.mp3", ["-c:a", "libmp3lame", "-b:a", "32k"]),
                           ("coded.ogg", ["-c:a", "libvorbis"]), ("coded.flac", ["-c:a", "flac"]),
                           ("coded.aiff", ["-c:a", "pcm_s16be"]), ("float_44k.wav", ["-ar", "44100", "-c:a", "pcm_f32le"])):
            out = os.path.join(tmp, "conv_" + name)
            subprocess.run([FFMPEG, "-v", "error", "-y", "-i", src, *opts, out], check=True)
            items.append(("audio", name, open(out, "rb").read(), "accept", ""))
        items.append(("audio", "cut.mp3", items[-5][2][: len(items[-5][2]) // 2], "accept", ""))
    bad_bvh = [
        ("empty.bvh", "", "empty file"),
        ("binary.bvh", "\x00\x01\x02garbage", "expected 'HIERARCHY'"),
        ("two_hands.bvh", BVH.replace("JOINT RightHand", "JOINT RightArm"), "'RightArm' is used twice"),
        ("nan.bvh", BVH.replace("0 90 0 0 0 0 10", "0 90 0 0 0 0 nan"), "non-finite"),
        ("short_motion.bvh", BVH.replace("Frames: 3", "Frames: 5"), "truncated motion"),
        ("long_row.bvh", BVH.replace("0 90 0 0 0 0 20 0 0 0 0 0", "0 90 0 0 0 0 20 0 0 0 0 0 1"), "more than"),
        ("no_motion.bvh", BVH.split("MOTION")[0], "MOTION"),
        ("zero_frame_time.bvh", BVH.replace("Frame Time: 0.0333333", "Frame Time: 0"), "Frame Time"),
        ("rotation_pair.bvh", BVH.replace("CHANNELS 3 Zrotation Xrotation Yrotation\n    JOINT",
                                          "CHANNELS 2 Zrotation Xrotation\n    JOINT"), "rotation channels"),
    ]
    items += [("bvh", n, t.encode(), "refuse", says) for n, t, says in bad_bvh]
    items += [("bvh", "bom_crlf.bvh", ("\ufeff" + BVH).replace("\n", "\r\n").encode(), "accept", ""),
              ("bvh", "tabs.bvh", BVH.replace("  ", "\t").encode(), "accept", ""),
              ("bvh", "no_frames.bvh", BVH.split("Frames: 3")[0].encode() + b"Frames: 0\nFrame Time: 0.0333333\n",
               "accept", "")]
    items += [
        ("model", "empty.cvb", b"", "refuse", "too short"),
        ("model", "truncated.cvb", demo[: len(demo) // 2], "refuse", ""),
        ("model", "flipped.cvb", demo[:-100] + bytes([demo[-100] ^ 0xFF]) + demo[-99:], "refuse", ""),
        ("model", "wav_as.cvb", good_wav, "refuse", "model"),
        ("model", "json_as.cvb", b'{"a": 1}' * 10, "refuse", "model"),
        ("model", "future.cvb", with_checksum(demo, lambda h: h["__metadata__"].update(
            {"coverbal.format_version": "999"})), "refuse", "version"),
        ("model", "not_coverbal.cvb", with_checksum(demo, lambda h: h["__metadata__"].update(
            {"coverbal.format": "something-else"})), "refuse", "not a Coverbal model"),
        ("model", "a_folder.cvb", None, "refuse", ""),
    ]
    items += [
        ("labels", "empty.csv", b"", "refuse", "empty label file"),
        ("labels", "nolabel.csv", b"frame,value\n0,1\n", "refuse", "no 'label' column"),
        ("labels", "words.csv", b"frame,label\n0,yes\n", "refuse", "not a label number"),
        ("labels", "gap.csv", b"frame,label\n0,1\n2,1\n", "refuse", "without gaps"),
        ("labels", "short_row.csv", b"label,name,frame\n1\n", "refuse", "cells"),
        ("labels", "big.csv", b"label\n" + b"7\n" * 30, "refuse", ""),
        ("labels", "bom_semicolon.csv", "\ufeffframe;label\r\n".encode() + b"".join(
            b"%d;%d\r\n" % (i, i % 2) for i in range(30)), "accept", ""),
        ("labels", "quoted.csv", b'"label","name"\n' + b'"1","a, b"\n' * 30, "accept", ""),
    ]
    return items


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("corpus")
    out = []
    for kind, name, data, verdict, says in corpus(str(tmp)):
        path = os.path.join(str(tmp), kind + "_" + name)
        if data is None:
            os.mkdir(path)
        else:
            open(path, "wb").write(data)
        out.append((kind, path, verdict, says))
    # For label files: a 2 s speech file to go with them (30 frames at 15 fps).
    speech = os.path.join(str(tmp), "speech_for_labels.wav")
    open(speech, "wb").write(wav_bytes(tone(2.0)))
    return out, speech, str(tmp)


def run_tool(*args):
    quiet = ["--progress", "none"] if args[0] in ("generate", "features") else []
    proc = subprocess.run([TOOL, *args, *quiet], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True, errors="replace", timeout=300)
    return proc.returncode, proc.stdout + proc.stderr


def cli_for(kind, path, speech, tmp):
    out = os.path.join(tmp, "out.bvh")
    if kind == "audio":
        return [("generate", DEMO, path, "-o", out), ("features", path, "-o", os.path.join(tmp, "f.csv"))]
    if kind == "bvh":
        return [("bvh-info", path)]
    if kind == "model":
        return [("info", path), ("generate", path, speech, "-o", out)]
    return [("generate", DEMO, speech, "--labels-in", path, "-o", out)]


def test_every_file_through_the_tool(files):
    items, speech, tmp = files
    wrong = []
    for kind, path, verdict, says in items:
        for args in cli_for(kind, path, speech, tmp):
            code, text = run_tool(*args)
            name = os.path.basename(path)
            if verdict == "accept":
                if code != 0 or "Traceback" in text:
                    wrong.append(f"{name} via {args[0]}: refused (exit {code}): {text.strip()[-300:]}")
                elif says and says not in text:
                    wrong.append(f"{name} via {args[0]}: accepted without the warning '{says}': {text[-300:]}")
            else:
                if code != 1:
                    wrong.append(f"{name} via {args[0]}: exit {code} (expected 1, a clear refusal): {text[-300:]}")
                elif path not in text:
                    wrong.append(f"{name} via {args[0]}: refusal does not name the file: {text.strip()[-300:]}")
                elif says and says not in text:
                    wrong.append(f"{name} via {args[0]}: refusal does not say '{says}': {text.strip()[-300:]}")
    assert not wrong, "\n".join(wrong)


def test_every_file_through_python(files):
    items, speech, _ = files
    model = _coverbal.load_model(DEMO)
    wrong = []
    for kind, path, verdict, says in items:
        name = os.path.basename(path)
        try:
            if kind == "audio":
                result = _coverbal.generate(model, path)
            elif kind == "bvh":
                result = _coverbal.read_bvh(path)
            elif kind == "model":
                result = _coverbal.load_model(path)
            else:
                continue  # label files are the tool's (--labels-in); Python takes label lists
            if verdict == "refuse":
                wrong.append(f"{name}: accepted")
            elif says and not any(says in w for w in result.get("warnings", [])):
                wrong.append(f"{name}: no warning '{says}' in {result.get('warnings')}")
        except _coverbal.InputError as e:
            if verdict == "accept":
                wrong.append(f"{name}: refused: {e}")
            elif path not in str(e):
                wrong.append(f"{name}: refusal does not name the file: {e}")
    assert not wrong, "\n".join(wrong)

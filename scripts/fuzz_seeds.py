#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Writes the fuzzers' seed corpora (native/fuzz/seeds/<target>/), all generated here, nothing licensed:
a small BVH in a few spellings, label CSVs, short tone bursts in every container the audio reader opens
(WAV PCM/float, FLAC, Ogg Vorbis, MP3 through ffmpeg), and a tiny model trained by `coverbal train` on a
generated take.   scripts/fuzz_seeds.py --coverbal build/native/coverbal [--out native/fuzz/seeds]
"""
import argparse
import math
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import wave

import repo

ROOT = repo.ROOT


def arm_bvh(frames, fps=30.0):
    """A hips-spine-arm skeleton whose right wrist rises and falls (so annotation finds gestures)."""
    joints = ["Hips", "Spine", "RightShoulder", "RightArm", "RightForeArm", "RightHand",
              "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand"]
    text = ["HIERARCHY", "ROOT Hips", "{", "  OFFSET 0 0 0",
            "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
            "  JOINT Spine", "  {", "    OFFSET 0 20 0", "    CHANNELS 3 Zrotation Xrotation Yrotation"]
    for side, sign in (("Right", -1), ("Left", 1)):
        text += [f"    JOINT {side}Shoulder", "    {", f"      OFFSET {sign * 5} 25 0",
                 "      CHANNELS 3 Zrotation Xrotation Yrotation",
                 f"      JOINT {side}Arm", "      {", f"        OFFSET {sign * 10} 0 0",
                 "        CHANNELS 3 Zrotation Xrotation Yrotation",
                 f"        JOINT {side}ForeArm", "        {", f"          OFFSET {sign * 25} 0 0",
                 "          CHANNELS 3 Zrotation Xrotation Yrotation",
                 f"          JOINT {side}Hand", "          {", f"            OFFSET {sign * 25} 0 0",
                 "            CHANNELS 3 Zrotation Xrotation Yrotation",
                 "            End Site", "            {", f"              OFFSET {sign * 8} 0 0",
                 "            }", "          }", "        }", "      }", "    }"]
    text += ["  }", "}", "MOTION", f"Frames: {frames}", f"Frame Time: {1 / fps:.7f}"]
    for f in range(frames):
        t = f / fps
        lift = 70 * max(0.0, math.sin(2 * math.pi * t / 4.0)) ** 2  # gesture for half of every 4 s
        row = [0, 90, 0, 0, 0, 0, 0, 0, 0]
        for sign in (-1, 1):
            row += [0, 0, 0, sign * (-75 + lift), 0, 0, sign * lift * 0.6, 0, 0, 0, 0, 0]
        text.append(" ".join(f"{v:.4f}" for v in row))
    assert len(joints) == 10
    return "\n".join(text) + "\n"


def speech_like(seconds, rate=16000):
    """Voiced bursts with an f0 contour, silent gaps: enough for the features' every branch."""
    out = []
    for i in range(int(seconds * rate)):
        t = i / rate
        on = (t % 2.0) < 1.2
        f0 = 120 + 30 * math.sin(2 * math.pi * 0.7 * t)
        phase = 2 * math.pi * f0 * t
        s = sum(math.sin(k * phase) / k for k in range(1, 12)) * 0.2 if on else 0.0
        out.append(s)
    return out


def write_wav(path, samples, rate=16000, width=2):
    with wave.open(path, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(width)
        w.setframerate(rate)
        w.writeframes(b"".join(struct.pack("<h", int(max(-1, min(1, s)) * 32767)) for s in samples))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--coverbal", required=True, help="the coverbal tool (build/native/coverbal)")
    ap.add_argument("--out", default=os.path.join(ROOT, "native", "fuzz", "seeds"))
    args = ap.parse_args()
    for sub in ("bvh", "audio", "model", "labels"):
        os.makedirs(os.path.join(args.out, sub), exist_ok=True)

    def put(sub, name, data):
        mode = "wb" if isinstance(data, bytes) else "w"
        with open(os.path.join(args.out, sub, name), mode) as f:
            f.write(data)

    small = arm_bvh(4)
    put("bvh", "arm.bvh", small)
    put("bvh", "arm_crlf.bvh", small.replace("\n", "\r\n"))
    put("bvh", "arm_tabs.bvh", small.replace("  ", "\t"))
    put("bvh", "empty_motion.bvh", arm_bvh(0))
    put("labels", "full.csv", "frame,time_s,label,name,p_rest,p_gesture\n0,0.000000,0,rest,0.9,0.1\n"
        "1,0.066667,1,gesture,0.2,0.8\n2,0.133333,1,gesture,0.3,0.7\n")
    put("labels", "only.csv", "label\n0\n1\n1\n0\n")
    put("labels", "semicolon.csv", "\ufeffframe;label\r\n0;1\r\n1;0\r\n")
    put("labels", "quoted.csv", '"frame","label","name"\n"0","2","a, b"\n')

    with tempfile.TemporaryDirectory() as tmp:
        wav = os.path.join(tmp, "tone.wav")
        write_wav(wav, speech_like(0.3))
        shutil.copy(wav, os.path.join(args.out, "audio", "tone_pcm16.wav"))
        ffmpeg = shutil.which("ffmpeg")
        if not ffmpeg:
            sys.exit("fuzz_seeds: ffmpeg is needed for the FLAC, Ogg and MP3 seeds")
        for name, opts in (("tone_float_8k.wav", ["-ar", "8000", "-c:a", "pcm_f32le"]),
                           ("tone_stereo.flac", ["-ac", "2", "-c:a", "flac"]),
                           ("tone.ogg", ["-c:a", "libvorbis", "-b:a", "32k"]),
                           ("tone.mp3", ["-c:a", "libmp3lame", "-b:a", "32k"]),
                           ("tone_44k.aiff", ["-ar", "44100", "-c:a", "pcm_s16be"])):
            subprocess.run([ffmpeg, "-v", "error", "-y", "-i", wav, *opts, os.path.join(args.out, "audio", name)],
                           check=True)
        # The tiny model: 8 s of generated take at the model's 15 fps.
        bvh, speech = os.path.join(tmp, "take.bvh"), os.path.join(tmp, "take.wav")
        with open(bvh, "w") as f:
            f.write(arm_bvh(240))
        write_wav(speech, speech_like(8.0))
        model = os.path.join(args.out, "model", "tiny.cvb")
        # Trained from inside the temporary folder with relative names: the model's provenance records the paths
        # it was given, and a seed must not carry one machine's temporary path.
        subprocess.run([os.path.abspath(args.coverbal), "train", "--take", "take.bvh:take.wav", "--latent-dim", "3",
                        "-o", os.path.abspath(model)], cwd=tmp, check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
    for sub in ("bvh", "audio", "model", "labels"):
        d = os.path.join(args.out, sub)
        print(f"{sub}: " + ", ".join(f"{n} ({os.path.getsize(os.path.join(d, n))} B)" for n in sorted(os.listdir(d))))


if __name__ == "__main__":
    main()

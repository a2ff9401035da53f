#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""How much recording conditions change the speech features themselves: for each speech file and each condition of
scripts/eval/degrade.py, the share of frames whose speech-activity flag equals the clean run's, and per feature
column the correlation with the clean values and the mean shift (in clean standard deviations) over frames that
speak in both runs. With --settings, the same for other FeatureConfig settings (e.g. the speech-activity
detector's), each compared with its own clean run.

With --webrtc, also WebRTC's voice activity detector (the `webrtcvad-wheels` package from PyPI, the VAD of
WebRTC's audio processing; aggressiveness 0-3, 30-ms frames, a motion frame speaks when most of its 30-ms frames
do) against its own clean run, next to ours.

usage: scripts/feature_robustness.py [SPEECH ...] [--settings "activity_range_db=50,gap_fill_s=0.3;..."]
                                     [--only "white noise,room"] [--webrtc] [--json OUT.json]
Default speech: assets/speech/jfk.flac. Prints a Markdown table per setting.
"""
import argparse
import json
import os
import sys

import numpy as np

import repo
from eval import degrade
from eval.audio import read_audio_mono


def parse_settings(text):
    out = {}
    for item in filter(None, (v.strip() for v in text.split(","))):
        key, _, value = item.partition("=")
        out[key.strip()] = float(value)
    return out


def features(cb, samples, rate, settings):
    f = cb.compute_features_samples(np.ascontiguousarray(samples, np.float32), float(rate), fps=15.0, **settings)
    return np.asarray(f["values"]), np.asarray(f["speaking"]).astype(bool), list(f["names"])


def measure(cb, path, settings, conditions, seed=0):
    x, rate = read_audio_mono(path)
    V, S, names = features(cb, x, rate, settings)
    rows = []
    for name, level, apply in conditions:
        Vd, Sd, _ = features(cb, apply(x, rate, seed), rate, settings)
        n = min(len(S), len(Sd))
        both = S[:n] & Sd[:n]
        corr, shift = [], []
        for k in range(V.shape[1]):
            a, b = V[:n][both, k], Vd[:n][both, k]
            ok = len(a) > 2 and a.std() > 0 and b.std() > 0
            corr.append(float(np.corrcoef(a, b)[0, 1]) if ok else float("nan"))
            shift.append(float((b.mean() - a.mean()) / a.std()) if ok else float("nan"))
        rows.append({"condition": name, "level": level, "speaking_agreement": float(np.mean(S[:n] == Sd[:n])),
                     "speaking_share": float(Sd.mean()), "correlation": corr, "shift": shift})
    return {"file": os.path.relpath(path, repo.ROOT) if path.startswith(repo.ROOT) else os.path.basename(path),
            "clean_speaking_share": float(S.mean()), "names": names, "rows": rows}


def webrtc_flags(vad, samples, rate, frames, fps=15.0):
    """WebRTC VAD decisions on 30-ms frames of 16-bit PCM at 16 kHz, pooled to `frames` motion frames (majority)."""
    if rate != 16000:
        raise SystemExit("feature_robustness: --webrtc needs 16 kHz speech (read_audio_mono resamples to it)")
    pcm = np.clip(np.round(np.asarray(samples) * 32767), -32768, 32767).astype("<i2")
    step = 480
    decisions = np.array([vad.is_speech(pcm[i:i + step].tobytes(), 16000) for i in range(0, len(pcm) - step + 1, step)])
    centres = (np.arange(len(decisions)) * step + step / 2) / rate
    out = np.zeros(frames, bool)
    for k in range(frames):
        sel = np.abs(centres - k / fps) < 0.5 / fps
        out[k] = decisions[sel].mean() > 0.5 if sel.any() else False
    return out


def measure_webrtc(path, conditions, modes=(1, 2, 3), seed=0):
    import webrtcvad
    x, rate = read_audio_mono(path)
    frames = int(np.ceil(len(x) / rate * 15.0 - 1e-9))
    rows = []
    for mode in modes:
        vad = webrtcvad.Vad(mode)
        clean = webrtc_flags(vad, x, rate, frames)
        agree = {}
        for name, level, apply in conditions:
            flags = webrtc_flags(vad, apply(x, rate, seed), rate, frames)
            agree["%s %s" % (name, level)] = float(np.mean(flags == clean))
        rows.append({"mode": mode, "clean_share": float(clean.mean()), "agreement": agree})
    return rows


def markdown(result, settings):
    names = result["names"]
    out = ["### %s, settings %s (clean speaking share %.2f)" % (
        result["file"], ", ".join("%s=%g" % kv for kv in settings.items()) or "default", result["clean_speaking_share"]),
        "", "| condition | speaking agrees | " + " | ".join("r %s" % n for n in names) + " |",
        "|---|---|" + "---|" * len(names)]
    for r in result["rows"]:
        out.append("| %s %s | %.3f | " % (r["condition"], r["level"], r["speaking_agreement"]) +
                   " | ".join("%.2f (%+.2f)" % (c, s) for c, s in zip(r["correlation"], r["shift"])) + " |")
    return "\n".join(out) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("speech", nargs="*", default=[os.path.join(repo.ROOT, "assets", "speech", "jfk.flac")])
    ap.add_argument("--settings", default="", help="';'-separated FeatureConfig settings, 'key=value,...' each "
                                                    "('' = the defaults)")
    ap.add_argument("--only", help="comma-separated condition names of scripts/eval/degrade.py")
    ap.add_argument("--webrtc", action="store_true", help="also WebRTC's VAD (pip install webrtcvad-wheels)")
    ap.add_argument("--json", help="also write the figures here")
    args = ap.parse_args(argv)
    conditions = degrade.CONDITIONS
    if args.only:
        wanted = [w.strip() for w in args.only.split(",")]
        conditions = [c for c in conditions if c[0] in wanted]
    cb = repo.load_native()
    results = []
    for text in args.settings.split(";"):
        settings = parse_settings(text)
        for path in args.speech:
            r = measure(cb, path, settings, conditions)
            r["settings"] = settings
            results.append(r)
            print(markdown(r, settings), flush=True)
    if args.webrtc:
        try:
            import webrtcvad  # noqa: F401
        except ImportError:
            print("feature_robustness: --webrtc needs the webrtcvad-wheels package (pip install webrtcvad-wheels)",
                  file=sys.stderr)
            return 1
        for path in args.speech:
            rows = measure_webrtc(path, conditions)
            results.append({"file": path, "webrtc": rows})
            names = list(rows[0]["agreement"])
            print("### WebRTC VAD on %s: agreement with its clean run\n" % os.path.basename(path))
            print("| aggressiveness (clean share) | " + " | ".join(names) + " |")
            print("|---|" + "---|" * len(names))
            for r in rows:
                print("| %d (%.2f) | " % (r["mode"], r["clean_share"]) +
                      " | ".join("%.3f" % r["agreement"][n] for n in names) + " |")
            print(flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

# SPDX-License-Identifier: GPL-3.0-or-later
"""Speech samples of a sound file inside Blender: through Blender's aud where this Blender has it (ffmpeg reads every
format), else through the native module's libsndfile reader. Errors are BakeError naming the file."""
import os

import numpy as np

from .bake import BakeError

def decode_audio(path, sample_rate=16000):
    """[N] float32 mono samples at sample_rate and the rate: through Blender's aud where this Blender has it
    (ffmpeg reads every format), else through the native module's libsndfile reader (WAV, AIFF, FLAC, Ogg, MP3):
    Debian 13's Blender has audaspace but no `aud` Python module. Raises BakeError naming the file."""
    try:
        import aud  # noqa: F401
    except ImportError:
        return decode_audio_native(path, sample_rate)
    return decode_audio_with_aud(path, sample_rate)


def decode_audio_native(path, sample_rate=16000):
    from ..core import native
    if not os.path.isfile(path):
        raise BakeError("sound file not found: %s" % path)
    cb = native.load()
    try:
        data, rate = cb.read_audio(path, float(sample_rate))
    except ValueError as e:  # InputError names the file
        raise BakeError(str(e) if path in str(e) else "cannot decode audio file %s: %s" % (path, e)) from e
    data = np.asarray(data, dtype=np.float32).reshape(-1)
    if data.size == 0:
        raise BakeError("audio file %s holds no samples" % path)
    return data, int(rate)


def decode_audio_with_aud(path, sample_rate=16000):
    """[N] float32 mono samples at sample_rate and the rate, decoded by Blender's audaspace (ffmpeg).

    aud aborts Blender on a missing file when data() is called, so existence and `specs` (which raises
    aud.error for unreadable files) are checked first."""
    import aud
    if not os.path.isfile(path):
        raise BakeError("sound file not found: %s" % path)
    try:
        sound = aud.Sound(path)
        sound.specs  # raises aud.error if no reader can open the file
        mono = sound.resample(float(sample_rate), True).rechannel(1)
        data = np.asarray(mono.data(), dtype=np.float32).reshape(-1)
    except aud.error as e:
        raise BakeError("cannot decode audio file %s: %s" % (path, e)) from e
    if data.size == 0:
        raise BakeError("audio file %s holds no samples" % path)
    if not np.all(np.isfinite(data)):
        raise BakeError("audio file %s holds non-finite samples (NaN or infinity)" % path)
    return data, sample_rate

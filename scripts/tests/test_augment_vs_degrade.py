# SPDX-License-Identifier: GPL-3.0-or-later
"""The core's training augmentation measured with the evaluation's own, separately written tools
(scripts/eval/degrade.py): the SNR it sets is the SNR degrade.py measures on real speech (within 0.5 dB), its rooms
have the RT60 degrade.py's Schroeder fit finds (within 20 %)."""
import os

import numpy as np
import pytest

import repo
from eval import degrade
from eval.audio import read_audio_mono

cb = repo.load_native()
JFK = os.path.join(repo.ROOT, "assets", "speech", "jfk.flac")


@pytest.mark.parametrize("colour", ["white", "pink", "brown"])
@pytest.mark.parametrize("snr", [5, 15, 25])
def test_snr_on_real_speech(colour, snr):
    x, rate = read_audio_mono(JFK)
    y = np.asarray(cb.degrade_samples(x.astype(np.float32), float(rate), "%s:%g" % (colour, snr), seed=snr))
    assert abs(degrade.measured_snr_db(x.astype(np.float32), y, rate) - snr) < 0.5


@pytest.mark.parametrize("rt60", [0.3, 0.5, 0.8])
def test_room_rt60(rt60):
    for seed in range(3):
        h = np.asarray(cb.room_impulse_response(16000.0, rt60, seed))
        assert abs(degrade.rt60_of(h, 16000) - rt60) < 0.2 * rt60

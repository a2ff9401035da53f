# SPDX-License-Identifier: GPL-3.0-or-later
"""The bundled demo model's gesture track on noisy, reverberant, band-limited, coded, pitch-shifted and rescaled copies
of a shared take (every condition of scripts/eval/degrade.py, made here) agrees with its clean run on at least 93 %
of frames, and its gesture share moves by at most 0.05 (the issue's goals are 85 % and 0.10; on this minute the
model reaches 0.98-1.00 and 0.017, so the bounds guard what holds today with a margin). The take is one the model
was trained on, so this guards against regressions; figures on unseen takes are in docs/crf.md."""
import os

import numpy as np
import pytest

import repo
from eval import degrade
from eval.audio import read_audio_mono

MODEL = os.path.join(repo.ROOT, "addon", "coverbal", "models", "demo.cvb")
CONDITIONS = degrade.CONDITIONS


@pytest.fixture(scope="module")
def clean_run():
    cb = pytest.importorskip("_coverbal")
    wav = repo.shared_data("zeggs", "001_Neutral_0.wav")
    if not os.path.exists(wav):
        pytest.skip("shared data not found: %s (the ZEGGS takes are not part of the project)" % wav)
    x, rate = read_audio_mono(wav)
    x = x[: int(60 * rate)]
    model = cb.load_model(MODEL)
    labels = np.asarray(cb.generate_samples(model, np.ascontiguousarray(x, np.float32), rate, fps=15.0)["labels"])
    assert 0.2 < labels.mean() < 0.9, labels.mean()  # the clean run itself gestures, and not all the time
    return cb, model, x, rate, labels


@pytest.mark.parametrize("name, level", [(c[0], c[1]) for c in CONDITIONS])
def test_labels_hold_in_other_recording_conditions(clean_run, name, level):
    cb, model, x, rate, clean = clean_run
    apply = next(f for n, l, f in CONDITIONS if (n, l) == (name, level))
    y = apply(x, rate, 0)
    labels = np.asarray(cb.generate_samples(model, np.ascontiguousarray(y, np.float32), rate, fps=15.0)["labels"])
    assert len(labels) == len(clean)
    assert np.mean(labels == clean) >= 0.93, (name, level, np.mean(labels == clean))
    assert abs(labels.mean() - clean.mean()) <= 0.05, (name, level, labels.mean(), clean.mean())

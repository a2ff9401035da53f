# SPDX-License-Identifier: GPL-3.0-or-later
"""Training augmentation from Python: AugmentConfig's text form, TrainOptions.augment, degrade_samples' shapes and
refusals (the degradations themselves are measured in native/tests/test_audio_augment.cpp and against
scripts/eval/degrade.py in scripts/tests/test_augment_vs_degrade.py)."""
import numpy as np
import pytest

import _coverbal as cb


def test_specs_round_trip_and_standard_is_the_core_set():
    standard = cb.AugmentConfig.standard()
    assert len(standard.copies) >= 8
    assert cb.AugmentConfig(spec="standard") == standard
    assert cb.AugmentConfig(spec=standard.spec).copies == standard.copies
    assert cb.AugmentConfig().spec == "none" and cb.AugmentConfig().copies == []
    c = cb.AugmentConfig(spec="telephone, white:20", seed=4)
    assert c.copies == ["band:300-3400", "white:20"] and c.seed == 4


@pytest.mark.parametrize("spec,says", [("room:9", "RT60"), ("hum:2", "unknown kind"), ("white:x", "not a number")])
def test_bad_specs_raise_value_error_quoting_the_item(spec, says):
    with pytest.raises(ValueError, match=says):
        cb.AugmentConfig(spec=spec)
    with pytest.raises(ValueError, match=says):
        cb.degrade_samples(np.zeros(100, np.float32), 16000.0, spec)


def test_train_options_carry_the_augmentation():
    o = cb.TrainOptions(augment=cb.AugmentConfig(spec="pink:10,speed:1.1", seed=2))
    assert o.augment.copies == ["pink:10", "speed:1.1"] and o.augment.seed == 2


def test_degrade_samples_shapes_and_seeds():
    rng = np.random.default_rng(0)
    x = (0.1 * rng.standard_normal(16000)).astype(np.float32)
    for spec in ("white:10", "room:0.3", "telephone", "gain:-6", "ogg:32"):
        y = cb.degrade_samples(x, 16000.0, spec, seed=1)
        assert y.dtype == np.float32 and y.shape == x.shape, spec
        assert np.all(np.isfinite(y))
    assert cb.degrade_samples(x, 16000.0, "speed:0.8").shape == (20000,)
    np.testing.assert_array_equal(cb.degrade_samples(x, 16000.0, "pink:5", 3), cb.degrade_samples(x, 16000.0, "pink:5", 3))
    assert not np.array_equal(cb.degrade_samples(x, 16000.0, "pink:5", 3), cb.degrade_samples(x, 16000.0, "pink:5", 4))
    np.testing.assert_allclose(cb.degrade_samples(x.astype(np.float64), 16000.0, "gain:-6"), x * 10 ** (-6 / 20), rtol=1e-6)
    with pytest.raises(ValueError, match="mono"):
        cb.degrade_samples(np.zeros((100, 2), np.float32), 16000.0, "white:10")
    with pytest.raises(ValueError):
        cb.degrade_samples(x, 0.0, "white:10")

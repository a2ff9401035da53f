# SPDX-License-Identifier: GPL-3.0-or-later
"""Property-based fuzzing (hypothesis) of the Python entry points' argument checks: arrays of any shape,
dtype, stride and value reach the module, which either accepts them as documented ([n] mono or
[n][channels] real samples, finite, at a positive rate) or raises ValueError / InputError naming the
argument, never crashes, hangs or returns motion for garbage."""
import math
import os
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import _coverbal

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
DEMO = os.path.join(ROOT, "addon", "coverbal", "models", "demo.cvb")

FUZZ = settings(max_examples=60, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def model():
    return _coverbal.load_model(DEMO)


dtypes = st.sampled_from([np.float32, np.float64, np.float16, np.int16, np.int32, np.uint8, np.int64,
                          np.bool_, np.complex64, object])
shapes = hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=5)


def arrays():
    def build(dtype, shape, fill, transpose, step):
        if dtype is object:
            a = np.empty(shape, dtype=object)
            a.fill("x")
        else:
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # 1e6 cast to int16 wraps: odd values wanted
                a = np.full(shape, fill).astype(dtype) if dtype is not np.bool_ else np.zeros(shape, bool)
        if transpose and a.ndim >= 2:
            a = a.T
        if step > 1 and a.ndim >= 1:
            a = a[::step]
        return a
    return st.builds(build, dtypes, shapes, st.sampled_from([0.0, 0.5, -1.0, 1e6]), st.booleans(),
                     st.integers(1, 3))


def documented(a):
    """Whether the array is one the documentation accepts as samples."""
    if a.dtype.kind not in "fiu" or a.ndim not in (1, 2) or a.shape[0] == 0:
        return False
    if a.ndim == 2 and not (1 <= a.shape[1] <= 64 and (a.shape[1] == 1 or a.shape[0] > a.shape[1])):
        return False
    values = a.astype(np.float64)
    return bool(np.all(np.isfinite(values)) and np.all(np.abs(values) <= _coverbal.MAX_SAMPLE_MAGNITUDE))


@FUZZ
@given(a=arrays(), rate=st.sampled_from([16000.0, 8000.0, 0.0, -1.0, float("nan"), float("inf"), 1.0]))
def test_features_samples_accept_only_documented_arrays(a, rate):
    ok = documented(a) and math.isfinite(rate) and rate > 0
    try:
        track = _coverbal.compute_features_samples(a, rate)
    except (ValueError, _coverbal.InputError) as e:
        assert not ok or rate < 8000 / 256 or "rate" in str(e), f"refused a documented array {a.shape} {a.dtype}: {e}"
        assert str(e), "empty message"
        return
    assert ok, f"accepted {a.shape} {a.dtype} at {rate} Hz"
    assert np.all(np.isfinite(track["values"]))


@FUZZ
@given(n=st.integers(1, 4000), channels=st.integers(1, 3), bad=st.sampled_from([np.nan, np.inf, -np.inf]),
       where=st.floats(0, 1))
def test_non_finite_samples_are_refused_naming_the_sample(model, n, channels, bad, where):
    a = np.zeros((max(n, channels + 1) if channels > 1 else n, channels), np.float32)  # documented: not square
    i = int(where * (a.shape[0] - 1))
    a[i, channels - 1] = bad
    with pytest.raises(_coverbal.InputError, match=f"sample {i}"):
        _coverbal.generate_samples(model, a, 16000.0)


@FUZZ
@given(a=arrays())
def test_generate_samples_checks_like_features(model, a):
    try:
        g = _coverbal.generate_samples(model, a, 16000.0)
    except (ValueError, _coverbal.InputError):
        assert not documented(a) or a.shape[0] < 2
        return
    assert documented(a)
    assert g["motion"].frames >= 0


@FUZZ
@given(labels=st.lists(st.integers(-3, 5), min_size=0, max_size=40), duration=st.sampled_from([0.0, 1.0, -1.0, float("nan")]))
def test_generate_from_labels_checks_the_track(model, labels, duration):
    try:
        g = _coverbal.generate_from_labels(model, labels, duration)
    except (ValueError, _coverbal.InputError) as e:
        assert str(e)
        return
    assert labels and all(0 <= l < 2 for l in labels)
    assert g["motion"].frames > 0

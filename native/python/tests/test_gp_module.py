# SPDX-License-Identifier: GPL-3.0-or-later
"""The GPDM from Python: train_gpdm with held-out early stopping (report, returned point, bad input) and
the held-out reconstruction error."""
import numpy as np
import pytest

import _coverbal


def curve_takes(seed=3):
    """Two takes along a closed 3-D curve mapped smoothly into 20-D; even frames train (noisy), odd frames
    are held out (clean)."""
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(20, 3)), 0.5 * rng.normal(size=(20, 3))
    train, held, lengths = [], [], []
    for n, phase in ((120, 0.0), (100, 1.1)):
        u = phase + 2 * np.pi * np.arange(n) / 60.0
        z = 0.4 * np.stack([np.sin(u) + 2 * np.sin(2 * u), np.cos(u) - 2 * np.cos(2 * u), -np.sin(3 * u)], axis=1)
        clean = np.sin(z @ a.T) + z @ b.T
        noisy = clean + 0.05 * rng.normal(size=clean.shape)
        train.append(noisy[0::2])
        held.append(clean[1::2])
        lengths.append(train[-1].shape[0])
    return np.vstack(train), lengths, np.vstack(held)


def test_early_stopping_reports_checks_and_returns_the_best():
    y, lengths, held = curve_takes()
    validation = _coverbal.GpdmValidation(interval=5, rule=_coverbal.EarlyStoppingRule(patience=3, min_improvement=1e-3))
    model, report = _coverbal.train_gpdm(y, lengths, latent_dim=3, lbfgs=_coverbal.LbfgsParams(max_iterations=400),
                                         blas_threads=1, validation_poses=held, validation=validation)
    checks = report["validation"]
    assert checks[0]["iteration"] == 0
    assert all(c["iteration"] % 5 == 0 for c in checks[:-1])
    best = min(c["rms"] for c in checks)
    assert report["best_validation_rms"] == best
    assert report["best_validation_iteration"] in [c["iteration"] for c in checks]
    assert report["early_stopped"] and report["iterations"] < 400
    assert "held-out" in report["stop_reason"]
    # The returned model is the best check's: projecting the held-out poses again gives its error.
    assert model.reconstruction_rms(held, 30) == pytest.approx(best, rel=1e-9)
    assert model.reconstruction_rms(held, 30, threads=2) == pytest.approx(best, rel=1e-9)


def test_without_validation_poses_nothing_is_checked():
    y, lengths, _ = curve_takes()
    _, report = _coverbal.train_gpdm(y, lengths, latent_dim=3, lbfgs=_coverbal.LbfgsParams(max_iterations=20),
                                     blas_threads=1)
    assert report["validation"] == [] and report["best_validation_iteration"] == -1
    assert not report["early_stopped"]


def test_bad_validation_input_is_refused():
    y, lengths, held = curve_takes()
    with pytest.raises(ValueError, match="validation poses"):
        _coverbal.train_gpdm(y, lengths, latent_dim=3, lbfgs=_coverbal.LbfgsParams(max_iterations=5),
                             validation_poses=held[:, :7])
    with pytest.raises(ValueError, match="validation.*patience"):
        _coverbal.train_gpdm(y, lengths, latent_dim=3, lbfgs=_coverbal.LbfgsParams(max_iterations=5),
                             validation_poses=held,
                             validation=_coverbal.GpdmValidation(rule=_coverbal.EarlyStoppingRule(patience=0)))

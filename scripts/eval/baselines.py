# SPDX-License-Identifier: GPL-3.0-or-later
"""The systems scripts/evaluate.py compares, all producing pose vectors Y [T][D] (model pose layout) at the
output rate on the training skeleton:

- full pipeline: CRF labels -> segment selection + GP interpolation (the same calls as _coverbal.generate,
  re-run step by step so the transition windows are known; checked to reproduce generate's latent path);
- random selection: the same CRF label track, but the segment table's labels are shuffled (seeded) before
  selection, so segments are chosen regardless of their label; transitions still GP-interpolated;
- linear blend: the full pipeline's segment choice, but every transition window replaced by a linear blend in
  pose space between the poses just outside it (the conventional concatenation);
- direct mapping: ridge regression from a +-context window of normalised speech features to pose vectors
  (the paper's comparison), output smoothed by a Gaussian, both tuned by blocked CV on the training take;
- ground truth: the held-out take itself.

Needs the _coverbal module (scripts/repo.py loads it); the ridge and blends are numpy.
"""
import numpy as np


class PipelineParts:
    """The motion half of a model (a _coverbal.Model) as the pieces synthesis takes: GPDM, forward/backward
    predictors, the segment table [S][4] and the latent points."""

    def __init__(self, model):
        self.model = model
        self.gpdm = model.gpdm
        self.forward = model.forward
        self.backward = model.backward
        self.segments = np.asarray(model.segments, dtype=np.int32)
        self.latent = np.ascontiguousarray(model.latent)


def synthesize(cb, parts, labels, seed=0, segments=None):
    """cb.synthesize with the model's predictors (the pipeline's defaults apart from the seed)."""
    seg = parts.segments if segments is None else segments
    return cb.synthesize(list(map(int, labels)), parts.latent, seg, parts.forward, parts.backward,
                         cb.SynthesisConfig(seed=seed))


def decode(cb, parts, synthesis, out_fps, frames_out, decoding=None):
    """A synthesis (dict with latent [T][Q] and source [T] at the model rate) -> pose vectors [frames_out][D] at
    out_fps, as generate decodes it (decoding: one of cb.DECODINGS, default the core's default)."""
    return np.asarray(cb.decode_synthesis(parts.model, np.ascontiguousarray(synthesis["latent"]),
                                          np.ascontiguousarray(synthesis["source"], dtype=float), out_fps, frames_out,
                                          decoding))


def decode_gp_mean(cb, parts, latent, model_fps, out_fps, frames_out):
    """The paper's decoding of any latent path [T][Q] at model_fps: cubic resampling to out_fps, then the GP mean."""
    lat = cb.resample_latent(np.ascontiguousarray(latent), model_fps, out_fps, frames_out)
    return np.asarray(parts.gpdm.predict_mean(lat))


def shuffled_segment_labels(segments, seed):
    """Segment table [S][4] with column 0 (label) permuted: selection then ignores what a segment shows."""
    s = np.array(segments, copy=True)
    rng = np.random.default_rng(seed)
    s[:, 0] = rng.permutation(s[:, 0])
    return s


def transition_windows(synthesis, model_fps, out_fps, frames_out):
    """Output-rate frame mask [frames_out] of the GP-interpolated transition windows, and the list of windows
    (first, last) at the output rate. A window covers path[1] .. path[M-2] (path[0], path[M-1] are known
    segment frames, path[1], path[M-2] too: docs/synthesis.md), i.e. the interpolated frames strictly inside.
    Only accepted transitions count: a rejected one's record describes a length tried, and the piece was
    dropped (its frames come from the fallback roll-forward, not from an interpolation window)."""
    mask = np.zeros(frames_out, dtype=bool)
    windows = []
    r = out_fps / model_fps
    for t in synthesis["transitions"]:
        if not t.get("accepted", True):
            continue
        first_model = t["output_start"] + 1      # path[1]: last known frame before the gap
        last_model = t["output_start"] + t["length"] - 2  # path[M-2]: first known frame after it
        a = int(np.ceil(first_model * r))
        b = int(np.floor(last_model * r))
        a, b = max(0, a), min(frames_out - 1, b)
        if b - a >= 2:
            windows.append((a, b))
            mask[a + 1:b] = True
    return mask, windows


def linear_blend(Y, windows):
    """Replaces the frames strictly inside every window (a, b) by a linear blend from Y[a] to Y[b]."""
    out = np.array(Y, copy=True)
    for a, b in windows:
        w = np.linspace(0.0, 1.0, b - a + 1)[:, None]
        out[a:b + 1] = (1.0 - w) * Y[a][None, :] + w * Y[b][None, :]
    return out


# ---- direct mapping (ridge regression from a window of speech features to poses) -------------------------

def context_window(F, half_width):
    """[T][C] -> [T][(2h+1) C + 1]: features of frames t-h .. t+h (edge-padded) and a constant 1."""
    F = np.asarray(F, dtype=float)
    T = len(F)
    padded = np.pad(F, ((half_width, half_width), (0, 0)), mode="edge")
    cols = [padded[k:k + T] for k in range(2 * half_width + 1)]
    return np.concatenate(cols + [np.ones((T, 1))], axis=1)


def ridge_fit(X, Y, alpha):
    """W [C][D] minimising |X W - Y|^2 + alpha |W|^2 (the constant column is regularised too; it is tiny)."""
    A = X.T @ X + alpha * np.eye(X.shape[1])
    return np.linalg.solve(A, X.T @ Y)


def choose_ridge_alpha(X, Y, alphas, folds=5):
    """alpha with the lowest blocked (contiguous folds, no shuffling: frames are correlated) CV error."""
    T = len(X)
    edges = np.linspace(0, T, folds + 1).astype(int)
    errors = []
    for alpha in alphas:
        e = 0.0
        for k in range(folds):
            test = np.zeros(T, dtype=bool)
            test[edges[k]:edges[k + 1]] = True
            W = ridge_fit(X[~test], Y[~test], alpha)
            e += float(((X[test] @ W - Y[test]) ** 2).sum())
        errors.append(e / T)
    return float(alphas[int(np.argmin(errors))]), errors


def gaussian_smooth(Y, sigma_frames):
    """Each column of Y [T][D] convolved with a normalised Gaussian (edge-padded); sigma 0 returns Y."""
    Y = np.asarray(Y, dtype=float)
    if sigma_frames <= 0:
        return Y
    r = int(np.ceil(3 * sigma_frames))
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma_frames) ** 2)
    k /= k.sum()
    padded = np.pad(Y, ((r, r), (0, 0)), mode="edge")
    return np.stack([np.convolve(padded[:, d], k, mode="valid") for d in range(Y.shape[1])], axis=1)


class DirectMapping:
    """Ridge regression: normalised speech features in a +-half_width window (at the model rate) -> poses,
    the output smoothed in time by a Gaussian. alpha, then the smoothing width, are chosen by blocked CV on
    the training take (pose squared error), i.e. tuned the way a regression model is: for the mean pose."""

    def __init__(self, half_width=7, alphas=(1.0, 10.0, 100.0, 1000.0, 10000.0), sigmas=(0.0, 1.0, 2.0, 4.0)):
        self.half_width = half_width
        self.alphas = alphas
        self.sigmas = sigmas
        self.W = None
        self.alpha = None
        self.sigma = 0.0

    def fit(self, feature_tracks, pose_tracks, folds=5):
        X = np.concatenate([context_window(f, self.half_width) for f in feature_tracks])
        Y = np.concatenate(pose_tracks)
        self.alpha, self.cv_errors = choose_ridge_alpha(X, Y, self.alphas, folds)
        T = len(X)
        edges = np.linspace(0, T, folds + 1).astype(int)
        errors = []
        for sigma in self.sigmas:
            e = 0.0
            for k in range(folds):
                test = np.zeros(T, dtype=bool)
                test[edges[k]:edges[k + 1]] = True
                W = ridge_fit(X[~test], Y[~test], self.alpha)
                e += float(((gaussian_smooth(X[test] @ W, sigma) - Y[test]) ** 2).sum())
            errors.append(e / T)
        self.sigma = float(self.sigmas[int(np.argmin(errors))])
        self.smoothing_cv_errors = errors
        self.W = ridge_fit(X, Y, self.alpha)
        return self

    def predict(self, features, smooth=True):
        Y = context_window(features, self.half_width) @ self.W
        return gaussian_smooth(Y, self.sigma) if smooth else Y

# SPDX-License-Identifier: GPL-3.0-or-later
"""The motion model the evaluation scripts train: fewer GPDM iterations and a sparse model, so that a held-out
evaluation trains in about a minute per take (the core's defaults, GpdmConfig(), are what `coverbal train` and the
demo model use). scripts/evaluate.py, evaluate_robustness.py, evaluate_timing.py, evaluate_streaming.py --held-out
and eval/gap_blend.py all train with these."""

GPDM_ITERATIONS = 150  # L-BFGS iterations
GPDM_INDUCING = 200    # sparse GPDM inducing points


def add_arguments(ap):
    """--iterations and --inducing on an argparse parser, defaulting to the settings above."""
    ap.add_argument("--iterations", type=int, default=GPDM_ITERATIONS, help="GPDM L-BFGS iterations")
    ap.add_argument("--inducing", type=int, default=GPDM_INDUCING, help="sparse GPDM inducing points")


def gpdm_config(cb, inducing=GPDM_INDUCING, iterations=GPDM_ITERATIONS):
    """cb.GpdmConfig with these settings; the latent dimension and the rest are the core's defaults (9-D)."""
    return cb.GpdmConfig(inducing_points=inducing, lbfgs=cb.LbfgsParams(max_iterations=iterations))

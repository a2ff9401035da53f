# SPDX-License-Identifier: GPL-3.0-or-later
"""Training a model from a folder of takes (no bpy): what the Train Model operator runs on its worker thread.

A folder holds BVH takes; a take with an audio file of the same name (``take.wav``/``.flac``/``.ogg``/
``.mp3``) trains both halves, a BVH alone only the motion model (the paper's motion-only takes)."""
import os

from . import native

AUDIO_EXTENSIONS = (".wav", ".flac", ".ogg", ".mp3", ".aiff", ".aif")


class TrainingError(ValueError):
    """The training data cannot be used (message is meant for the artist)."""


def find_takes(folder):
    """[(bvh, audio or '')] for every BVH in folder (sorted by name). Raises TrainingError."""
    if not folder or not os.path.isdir(folder):
        raise TrainingError("training folder not found: %s" % (folder or "(none given)"))
    names = sorted(os.listdir(folder))
    takes = []
    for name in names:
        stem, ext = os.path.splitext(name)
        if ext.lower() != ".bvh":
            continue
        audio = next((os.path.join(folder, stem + a) for a in AUDIO_EXTENSIONS
                      if os.path.isfile(os.path.join(folder, stem + a))), "")
        takes.append((os.path.join(folder, name), audio))
    if not takes:
        raise TrainingError("no .bvh takes in %s" % folder)
    if not any(audio for _, audio in takes):
        raise TrainingError("no take in %s has speech (an audio file named like its BVH): the speech model "
                            "cannot be trained" % folder)
    return takes


def augment_choices():
    """[(spec, title, description)] for the Train Model menu: the core's default first, then the standard set and
    none (each spec is what TrainOptions.augment takes)."""
    cb = native.load()
    default = cb.TrainOptions().augment.spec
    standard = cb.AugmentConfig.standard().spec
    describe = {standard: ("Standard", "Also learn from copies of every take's speech through noise, rooms, a "
                                       "telephone band and speed changes: " + standard),
                "none": ("None", "Learn from the takes as recorded only")}
    choices = [("DEFAULT", "Default (%s)" % describe.get(default, (default, ""))[0],
                "The core's default: " + (default if default != standard else "the standard set"))]
    choices += [(spec, title, text) for spec, (title, text) in describe.items()]
    return choices


def gpdm_defaults():
    """The core's GPDM defaults the Train Model form shows: dict(latent_dim, iterations)."""
    config = native.load().GpdmConfig()
    return {"latent_dim": int(config.latent_dim), "iterations": int(config.lbfgs.max_iterations)}


def train(takes, output, latent_dim=None, iterations=None, inducing_points=None, progress=None, log=None,
          annotation=None, stop_early=False, augment=None):
    """Trains and saves a model to `output` (atomically; nothing is written when cancelled or failing).

    latent_dim, iterations None (or 0): the core's defaults (gpdm_defaults()).
    inducing_points None: the core's size rule (GpdmConfig.inducing_points' description; as `coverbal train`).
    annotation: one of the core's annotation schemes (native.load().annotation_schemes()); None: the default one.
    stop_early: stop the GPDM once its error on poses between the training frames stops improving
    (`iterations` stays the cap; docs/gpdm.md, "Held-out early stopping").
    augment: degraded copies of the speech the speech model also learns from, as an AugmentConfig spec
    ('standard', 'none', 'pink:15,room:0.5', ...); None or 'DEFAULT': the core's default (docs/features.md)."""
    cb = native.load()
    gpdm = cb.GpdmConfig()
    if latent_dim:
        gpdm.latent_dim = int(latent_dim)
    if iterations:
        lbfgs = gpdm.lbfgs
        lbfgs.max_iterations = int(iterations)
        gpdm.lbfgs = lbfgs
    if inducing_points is not None:
        gpdm.inducing_points = int(inducing_points)
    try:
        labels = cb.AnnotationConfig() if annotation is None else cb.AnnotationConfig(scheme=annotation)
        extra = {} if augment in (None, "DEFAULT") else {"augment": cb.AugmentConfig(spec=augment)}
        model = cb.train_model(takes, gpdm=gpdm, annotation=labels, log=log, **extra,
                               progress=progress,
                               gpdm_validation_poses=cb.DEFAULT_EARLY_STOPPING_POSES if stop_early else 0)
    except ValueError as e:  # InputError names the file and the problem
        raise TrainingError(str(e)) from e
    model.save(output)
    return output

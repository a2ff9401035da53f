# SPDX-License-Identifier: GPL-3.0-or-later
"""Train Model: a model from a folder of takes, in the background."""
import os


import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty

from ..core import native, training
from .jobs import refuse_while_busy
from .ops_common import USER_ERRORS, ReportingJob

_scheme_items = []
_augment_choice_items = []


def _annotation_scheme_items():
    """The core's annotation schemes (the default first) for the Labels menu; Blender keeps only pointers to
    these strings, so the list is held here."""
    if not _scheme_items:
        ok, _ = native.available()
        schemes = native.load().annotation_schemes() if ok else [("NONE", "(native module unavailable)", "")]
        _scheme_items[:] = [(name, title, description) for name, title, description in schemes]
    return _scheme_items


def _augment_items():
    """The core's augmentation choices (its default first) for the Speech Augmentation menu, held like the schemes."""
    if not _augment_choice_items:
        ok, _ = native.available()
        choices = training.augment_choices() if ok else [("DEFAULT", "Default", "")]
        _augment_choice_items[:] = [(spec, title, text) for spec, title, text in choices]
    return _augment_choice_items


class COVERBAL_OT_train_model(ReportingJob, bpy.types.Operator):
    """Train a model from a folder of takes: BVH files, each with an audio file of the same name for the
    speech model (a BVH alone adds to the motion model). Runs in the background; Esc cancels"""
    bl_idname = "coverbal.train_model"
    bl_label = "Train Model"

    directory: StringProperty(name="Takes Folder", subtype='DIR_PATH')
    output: StringProperty(name="Model File", subtype='FILE_PATH',
                           description="Where to write the model (default: model.cvb in the takes folder)")
    # 0: the core's default (training.gpdm_defaults(); the form shows it when opened)
    latent_dim: IntProperty(name="Latent Dimensions", default=0, min=0, max=30,
                            description="GPDM latent dimensions (the default is the paper's)")
    iterations: IntProperty(name="Iterations", default=0, min=0, max=5000,
                            description="GPDM optimiser iterations")
    stop_early: BoolProperty(name="Stop Early", default=False,
                             description="Stop the motion model once its error on poses between the training "
                             "frames stops improving (Iterations stays the limit); usually much faster")
    use_for_link: BoolProperty(name="Use for Selected Link", default=True,
                               description="Make the selected strip link use the new model")
    annotation: EnumProperty(
        name="Labels", items=lambda self, context: _annotation_scheme_items(),
        description="How the training motion is labelled, i.e. what the speech model learns to predict")
    augment: EnumProperty(
        name="Speech Augmentation", items=lambda self, context: _augment_items(),
        description="Also train the speech model on degraded copies of the takes' speech (noise, rooms, telephone, "
        "speed), so it holds up on recordings made elsewhere")

    _interactive = False  # set when started from the UI: then training runs as a modal job

    @classmethod
    def poll(cls, context):
        return not refuse_while_busy(cls)

    def invoke(self, context, event):
        self._interactive = True
        try:
            for key, value in training.gpdm_defaults().items():
                if not self.properties.is_property_set(key):
                    setattr(self, key, value)
        except USER_ERRORS:
            pass  # no native module: _start says so
        if not self.directory:
            context.window_manager.fileselect_add(self)  # Blender calls execute() after the file browser
            return {'RUNNING_MODAL'}
        return self._start(context, modal=True)

    def execute(self, context):
        return self._start(context, modal=self._interactive)

    def _start(self, context, modal):
        folder = bpy.path.abspath(self.directory)
        output = bpy.path.abspath(self.output) if self.output else os.path.join(folder, "model.cvb")
        try:
            native.load()
            takes = training.find_takes(folder)
            if os.path.isdir(output):
                raise training.TrainingError("model file path is a folder: %s" % output)
        except USER_ERRORS as e:
            self.report({'ERROR'}, "Coverbal: %s" % e)
            return {'CANCELLED'}
        latent_dim, iterations, annotation, stop_early, augment = (self.latent_dim, self.iterations, self.annotation,
                                                                   self.stop_early, self.augment)
        scene = context.scene
        link_index = scene.coverbal.link_index if self.use_for_link else -1

        def work(progress):
            return training.train(takes, output, latent_dim, iterations, progress=progress, annotation=annotation,
                                  stop_early=stop_early, augment=augment)

        def finish(ctx, path):
            links = ctx.scene.coverbal.links
            if 0 <= link_index < len(links):
                links[link_index].model_path = path
            self.report({'INFO'}, "Coverbal: trained %s from %d takes" % (path, len(takes)))
            return {'FINISHED'}

        return self.run_job(context, work, finish, "train", modal=modal)

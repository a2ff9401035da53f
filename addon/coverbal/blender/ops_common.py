# SPDX-License-Identifier: GPL-3.0-or-later
"""What the operators share: the errors an artist can act on, the active armature, warnings as reports, the
reporting job mixin."""


from ..core import models, native, pipeline, retarget, training
from . import bake, compat, links
from .jobs import JobOperatorMixin, refuse_while_busy, report_internal_error


# Errors the artist can act on: reported, never a traceback.
USER_ERRORS = (native.NativeModuleError, models.ModelError, pipeline.SourceError, pipeline.GenerationUnavailable,
               training.TrainingError,
               retarget.RetargetError, bake.BakeError)


def active_armature(context):
    """The active character's armature: the active object's own, if it is the armature, its body or a part."""
    return links.character_armature(context.active_object)


def poll_armature(cls, context):
    if refuse_while_busy(cls):
        return False
    if active_armature(context) is None:
        compat.set_poll_message(cls, "Select an armature or the character's body first")
        return False
    return True


def report_warnings(op, warnings, notes=()):
    for w in warnings[:5]:
        op.report({'WARNING'}, "Coverbal: " + w)
    if len(warnings) > 5:
        op.report({'WARNING'}, "Coverbal: %d more bone-map warnings" % (len(warnings) - 5))
    for n in notes:
        op.report({'INFO'}, "Coverbal: " + n)


FRAME_START_SCENE = -1000000  # "not given": use the scene's start frame

class ReportingJob(JobOperatorMixin):
    """A job whose USER_ERRORS end in an error report and a clean cancel; anything else is a bug, reported as an
    internal error (its traceback goes to a log file, not the console) and cancelled too."""

    def job_failed(self, context, error):
        if isinstance(error, USER_ERRORS):
            self.report({'ERROR'}, "Coverbal: %s" % error)
            return {'CANCELLED'}
        return report_internal_error(self, error, "running %s" % getattr(self, "bl_label", "a job"))

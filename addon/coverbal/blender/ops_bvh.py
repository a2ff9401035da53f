# SPDX-License-Identifier: GPL-3.0-or-later
"""Bake BVH Motion: a BVH take of the training skeleton retargeted onto the active armature."""
import os


import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from ..core import native, pipeline, retarget, timing
from . import bake
from .properties import BAKE_MODES
from .ops_common import FRAME_START_SCENE, USER_ERRORS, ReportingJob, active_armature, poll_armature, report_warnings

def _retarget_options(op):
    return retarget.RetargetOptions(face_forward=op.face_forward, root_motion=op.root_motion,
                                    plant_legs=op.plant_legs)


class COVERBAL_OT_bake_bvh(ReportingJob, bpy.types.Operator):
    """Retarget a BVH take of the training skeleton onto the active armature as a new action (the armature's existing actions are kept)"""
    bl_idname = "coverbal.bake_bvh"
    bl_label = "Bake BVH Motion"
    bl_options = {'REGISTER', 'UNDO'}

    filepath: StringProperty(name="BVH File", subtype='FILE_PATH')
    filter_glob: StringProperty(default="*.bvh", options={'HIDDEN'})
    max_seconds: FloatProperty(name="Seconds", default=0.0, min=0.0,
                               description="Bake only the first seconds of the take (0: all)")
    frame_start: IntProperty(name="Start Frame", default=FRAME_START_SCENE,
                             description="Scene frame of the take's first frame (default: scene start)")
    mode: EnumProperty(name="Result", items=BAKE_MODES, default='ACTIVE')
    face_forward: BoolProperty(name="Face Forward", default=True,
                               description="Remove the speaker's average heading")
    root_motion: BoolProperty(name="Root Motion", default=False,
                              description="Also transfer the hips translation")
    plant_legs: BoolProperty(name="Keep Feet Planted", default=retarget.RetargetOptions.plant_legs,
                             description="Leave the hips unrotated when legs hang from them, so the feet stay "
                                         "where they are; the spine carries the lean")

    @classmethod
    def poll(cls, context):
        return poll_armature(cls, context)

    def invoke(self, context, event):
        if self.frame_start == FRAME_START_SCENE:
            self.frame_start = context.scene.frame_start  # show the real value in the redo panel
        if not self.filepath:
            settings = context.scene.coverbal
            if settings.bvh_path:
                self.filepath = bpy.path.abspath(settings.bvh_path)
                self.max_seconds = settings.bvh_max_seconds
            else:
                context.window_manager.fileselect_add(self)
                return {'RUNNING_MODAL'}
        return self._start(context, modal=True)

    def execute(self, context):
        return self._start(context, modal=False)

    def _start(self, context, modal):
        obj = active_armature(context)
        scene = context.scene
        path = bpy.path.abspath(self.filepath)
        try:
            native.load()
            if not os.path.isfile(path):
                raise pipeline.SourceError("BVH file not found: %s" % (path or "(none given)"))
            bone_map = bake.ensure_bone_map(obj)
            target = bake.target_skeleton(obj)
        except USER_ERRORS as e:
            self.report({'ERROR'}, "Coverbal: %s" % e)
            return {'CANCELLED'}
        fps = timing.scene_fps(scene.render.fps, scene.render.fps_base)
        first = scene.frame_start if self.frame_start == FRAME_START_SCENE else self.frame_start
        options = _retarget_options(self)
        max_seconds = self.max_seconds

        def work(progress):
            motion = pipeline.source_motion_from_bvh(path, fps=fps, max_seconds=max_seconds, progress=progress)
            progress(0.8, "retargeting")
            return retarget.retarget(motion, target, bone_map, options)

        def finish(ctx, result):
            name = os.path.splitext(os.path.basename(path))[0]
            action = bake.write_action(obj, result, first, name, "bvh:" + os.path.abspath(path), self.mode)
            report_warnings(self, result.warnings, result.notes)
            self.report({'INFO'}, "Coverbal: baked %d frames of %s onto %s (%d bones) as action '%s'"
                        % (result.rotations.shape[0], os.path.basename(path), obj.name, len(result.bone_names),
                           action.name))
            return {'FINISHED'}

        return self.run_job(context, work, finish, "bake-bvh", modal=modal)

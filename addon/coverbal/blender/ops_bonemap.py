# SPDX-License-Identifier: GPL-3.0-or-later
"""Bone map operators: fill the map from the rig's names, apply a rig preset."""


import bpy
from bpy.props import EnumProperty

from ..core import bonemap
from . import bake
from .properties import PRESET_ITEMS
from .ops_common import active_armature, poll_armature

# ---- bone map -----------------------------------------------------------------------------------------

class COVERBAL_OT_auto_bone_map(bpy.types.Operator):
    """Fill the bone map from the best-matching preset (training skeleton, GENEA, Rigify, Mixamo) and bone-name heuristics"""
    bl_idname = "coverbal.auto_bone_map"
    bl_label = "Auto Bone Map"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return poll_armature(cls, context)

    def execute(self, context):
        obj = active_armature(context)
        mapping, preset = bake.auto_fill_bone_map(obj)
        label = bonemap.preset_label(preset, "name heuristics")
        self.report({'INFO'} if mapping else {'WARNING'}, "Coverbal: mapped %d of %d joints (%s)" % (len(mapping), len(bonemap.TRAINING_JOINTS),
                                                                          label))
        return {'FINISHED'}


class COVERBAL_OT_apply_preset(bpy.types.Operator):
    """Fill the bone map from one preset's bone names"""
    bl_idname = "coverbal.apply_bone_map_preset"
    bl_label = "Apply Bone Map Preset"
    bl_options = {'REGISTER', 'UNDO'}

    preset: EnumProperty(name="Preset", items=PRESET_ITEMS)

    @classmethod
    def poll(cls, context):
        return poll_armature(cls, context)

    def execute(self, context):
        obj = active_armature(context)
        mapping = bonemap.preset_for_armature(self.preset, [b.name for b in obj.data.bones])
        bake.fill_bone_map(obj, mapping, self.preset)
        if not mapping:
            self.report({'WARNING'}, "Coverbal: no bone of preset '%s' exists in %s"
                        % (bonemap.preset_label(self.preset), obj.name))
        return {'FINISHED'}

# SPDX-License-Identifier: GPL-3.0-or-later
"""Sidebar panels ('Coverbal' tab) in the 3D viewport and the Video Sequencer."""
import bpy

from ..core import bonemap, native
from . import compat


class COVERBAL_UL_links(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index=0):
        strip_ok = compat.find_strip(context.scene, item.strip) is not None
        row = layout.row(align=True)
        row.label(text=item.armature.name if item.armature else "(no armature)", icon='ARMATURE_DATA')
        row.label(text=item.strip or "(no strip)", icon='SOUND' if strip_ok else 'ERROR')


def _draw_native_status(layout):
    ok, reason = native.available()
    if not ok:
        box = layout.box()
        box.alert = True
        col = box.column(align=True)
        col.label(text="Native module unavailable", icon='ERROR')
        for line in _wrap(reason, 48):
            col.label(text=line)
    return ok


def _wrap(text, width):
    words, lines, line = text.split(), [], ""
    for w in words:
        if len(line) + len(w) + 1 > width and line:
            lines.append(line)
            line = w
        else:
            line = (line + " " + w).strip()
    return lines + ([line] if line else [])


def draw_links(layout, context):
    s = context.scene.coverbal
    layout.label(text="Speech Links")
    if compat.sequencer_scene_differs(context):  # Blender 5.0+: the sequencer may show another scene
        layout.label(text="Strips are taken from scene '%s', not the sequencer's '%s'"
                     % (context.scene.name, context.sequencer_scene.name), icon='ERROR')
    row = layout.row()
    row.template_list("COVERBAL_UL_links", "", s, "links", s, "link_index", rows=2)
    col = row.column(align=True)
    col.operator("coverbal.link_strip", icon='ADD', text="")
    col.operator("coverbal.unlink_strip", icon='REMOVE', text="")
    if 0 <= s.link_index < len(s.links):
        link = s.links[s.link_index]
        col = layout.column(align=True)
        col.prop(link, "armature")
        if context.scene.sequence_editor:
            ed = context.scene.sequence_editor
            col.prop_search(link, "strip", ed, "strips_all" if hasattr(ed, "strips_all") else "sequences_all")
        else:
            col.prop(link, "strip")
        col.prop(link, "model_path")
        col.prop(link, "seed")
        col.prop(link, "beat_timing")
    col = layout.column(align=True)
    col.prop(s, "bake_mode")
    row = col.row(align=True)
    row.prop(s, "face_forward")
    row.prop(s, "root_motion")
    row = layout.row(align=True)
    row.operator("coverbal.bake_gestures", icon='ARMATURE_DATA')
    row.operator("coverbal.bake_all")
    layout.operator("coverbal.resynthesize", icon='FILE_REFRESH')
    layout.operator("coverbal.train_model", icon='EXPERIMENTAL')


def draw_bone_map(layout, obj):
    settings = obj.coverbal
    row = layout.row(align=True)
    row.label(text="Bone Map" + (" (%s)" % bonemap.preset_label(settings.detected_preset)
                                 if settings.detected_preset else ""))
    row.operator("coverbal.auto_bone_map", text="", icon='AUTO')
    row.operator_menu_enum("coverbal.apply_bone_map_preset", "preset", text="", icon='PRESET')
    if not len(settings.bone_map):
        layout.label(text="Empty: press Auto to fill it", icon='INFO')
        return
    col = layout.column(align=True)
    for item in settings.bone_map:
        row = col.row(align=True)
        split = row.split(factor=0.4, align=True)
        split.label(text=item.source)
        split.prop_search(item, "target", obj.data, "bones", text="")


class COVERBAL_PT_view3d(bpy.types.Panel):
    bl_label = "Coverbal"
    bl_idname = "COVERBAL_PT_view3d"
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Coverbal"

    def draw(self, context):
        layout = self.layout
        _draw_native_status(layout)
        obj = context.active_object
        if obj is not None and obj.type == 'ARMATURE':
            box = layout.box()
            draw_bone_map(box, obj)
            s = context.scene.coverbal
            col = layout.column(align=True)
            col.prop(s, "bvh_path")
            col.prop(s, "bvh_max_seconds")
            col.operator("coverbal.bake_bvh", icon='IMPORT')
        else:
            layout.label(text="Select an armature to map and bake", icon='INFO')
        draw_links(layout.box(), context)


class COVERBAL_PT_sequencer(bpy.types.Panel):
    bl_label = "Coverbal"
    bl_idname = "COVERBAL_PT_sequencer"
    bl_space_type = 'SEQUENCE_EDITOR'
    bl_region_type = 'UI'
    bl_category = "Coverbal"

    def draw(self, context):
        _draw_native_status(self.layout)
        draw_links(self.layout, context)


CLASSES = (COVERBAL_UL_links, COVERBAL_PT_view3d, COVERBAL_PT_sequencer)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)

# SPDX-License-Identifier: GPL-3.0-or-later
"""Sidebar panels ('Coverbal' tab) in the 3D viewport and the Video Sequencer.

The main panel is the speech workflow (links, the selected link's settings and status, Bake / Resynthesize /
Bake All, Add Gesture Span); everything else is a sub-panel, closed until opened: Scene Options (settings every
link's bake uses), Bone Map, BVH Motion (3D viewport), Train Model. Texts are kept short and fields use the
property-split layout so nothing is cut at the default sidebar width.
"""
import bpy

from ..core import bonemap, native
from . import compat, links

TEXT_WIDTH = 34  # characters of a full-width label that fit the default sidebar width
DEMO_MODEL_LABEL = "Demo model (bundled)"


class COVERBAL_UL_links(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index=0):
        strip = links.find_strip(context.scene, item)
        problem = strip is None or links.sound_problem(strip) is not None
        row = layout.row(align=True)
        row.label(text=item.armature.name if item.armature else "(no armature)", icon='ARMATURE_DATA')
        row.label(text=strip.name if strip is not None else (item.strip or "(no strip)"),
                  icon='ERROR' if problem else 'SOUND')


def _draw_native_status(layout):
    ok, reason = native.available()
    if not ok:
        box = layout.box()
        box.alert = True
        col = box.column(align=True)
        col.label(text="Native module unavailable", icon='ERROR')
        for line in _wrap(reason, TEXT_WIDTH):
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


def _labels(layout, text, icon='NONE', width=TEXT_WIDTH):
    col = layout.column(align=True)
    for k, line in enumerate(_wrap(text, width)):
        col.label(text=line, icon=icon if k == 0 else 'BLANK1')
    return col


def _selected_link(context):
    s = context.scene.coverbal
    return s.links[s.link_index] if 0 <= s.link_index < len(s.links) else None


def draw_links(layout, context):
    """The speech workflow: what the main panel shows."""
    scene = context.scene
    s = scene.coverbal
    if compat.sequencer_scene_differs(context):  # Blender 5.0+: the sequencer may show another scene
        _labels(layout, "Strips come from scene '%s'" % scene.name, 'ERROR')
    layout.label(text="Speech Links")
    row = layout.row()
    row.template_list("COVERBAL_UL_links", "", s, "links", s, "link_index", rows=2)
    col = row.column(align=True)
    col.operator("coverbal.link_strip", icon='ADD', text="")
    col.operator("coverbal.unlink_strip", icon='REMOVE', text="")
    link = _selected_link(context)
    if not len(s.links):
        box = layout.box()
        _labels(box, "Start here: select the character, add a sound strip (Sequencer: Add > Sound), press +",
                'INFO')
        return
    if link is None:
        layout.label(text="Select a link in the list", icon='INFO')
    else:
        col = layout.column()
        col.use_property_split = True
        col.use_property_decorate = False
        col.prop(link, "armature", text="Character")
        if scene.sequence_editor:
            ed = scene.sequence_editor
            col.prop_search(link, "strip", ed, "strips_all" if hasattr(ed, "strips_all") else "sequences_all",
                            text="Speech")
        else:
            col.prop(link, "strip", text="Speech")
        row = col.row(align=True)
        if link.model_path:
            row.prop(link, "model_path", text="Model")
            row.operator("coverbal.use_demo_model", text="", icon='X')
        else:  # an empty field means the bundled model: say so
            split = row.split(factor=0.4, align=True)
            split.alignment = 'RIGHT'
            split.label(text="Model")
            split.label(text=DEMO_MODEL_LABEL)
        row.operator("coverbal.pick_model", text="", icon='FILEBROWSER')
        col.prop(link, "seed")
        col.prop(link, "gesture_amount", text="Gesturing", slider=True)  # "Gesture Amount" is cut at the default width
        col.prop(link, "beat_timing")
        icon, text = links.status(scene, link)
        _labels(layout, text, icon)
        channel = links.track_channel(scene, link)
        if channel > 0:
            layout.label(text="Gesture track: channel %d" % channel, icon='SEQ_STRIP_DUPLICATE')
    col = layout.column(align=True)
    col.scale_y = 1.3
    col.operator("coverbal.bake_gestures", icon='ARMATURE_DATA')
    row = layout.row(align=True)
    row.operator("coverbal.resynthesize", text="Resynthesize", icon='FILE_REFRESH')
    row.operator("coverbal.bake_all", text="Bake All")
    layout.operator("coverbal.add_gesture_span", icon='ADD')


def draw_scene_options(layout, context):
    s = context.scene.coverbal
    layout.label(text="Used by every link's bake")
    col = layout.column()
    col.use_property_split = True
    col.use_property_decorate = False
    col.prop(s, "bake_mode")
    col.prop(s, "face_forward")
    col.prop(s, "root_motion")
    col.prop(s, "plant_legs", text="Feet Planted")
    col.prop(s, "fit_scene_range", text="Fit Range")


def draw_bone_map(layout, obj):
    settings = obj.coverbal
    row = layout.row(align=True)
    row.label(text=bonemap.preset_label(settings.detected_preset) if settings.detected_preset else obj.name,
              icon='ARMATURE_DATA')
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
    if any(not item.target for item in settings.bone_map):
        _labels(layout, "An empty row is not driven. Hips (root) is left empty on purpose for rigs whose legs "
                "must stay planted", 'INFO')


def _bone_map_armature(context):
    obj = links.character_armature(context.active_object)
    if obj is not None:
        return obj
    link = _selected_link(context)
    return link.armature if link is not None else None


def draw_bvh(layout, context):
    s = context.scene.coverbal
    col = layout.column()
    col.use_property_split = True
    col.use_property_decorate = False
    col.prop(s, "bvh_path", text="File")
    col.prop(s, "bvh_max_seconds")
    layout.operator("coverbal.bake_bvh", icon='IMPORT')


def draw_train(layout, context):
    _labels(layout, "A folder of BVH takes, each with its audio file", 'INFO')
    layout.operator("coverbal.train_model", icon='EXPERIMENTAL')


class _Main:
    bl_label = "Coverbal"
    bl_region_type = 'UI'
    bl_category = "Coverbal"

    def draw(self, context):
        _draw_native_status(self.layout)
        draw_links(self.layout, context)


class COVERBAL_PT_view3d(_Main, bpy.types.Panel):
    bl_idname = "COVERBAL_PT_view3d"
    bl_space_type = 'VIEW_3D'


class COVERBAL_PT_sequencer(_Main, bpy.types.Panel):
    bl_idname = "COVERBAL_PT_sequencer"
    bl_space_type = 'SEQUENCE_EDITOR'


def _sub(parent, key, label, draw, poll=None):
    """A sub-panel of `parent`, closed by default."""
    attrs = dict(bl_label=label, bl_idname="%s_%s" % (parent.bl_idname, key), bl_space_type=parent.bl_space_type,
                 bl_region_type='UI', bl_category="Coverbal", bl_parent_id=parent.bl_idname,
                 bl_options={'DEFAULT_CLOSED'}, draw=lambda self, context: draw(self.layout, context))
    if poll is not None:
        attrs["poll"] = classmethod(lambda cls, context: poll(context))
    return type(attrs["bl_idname"], (bpy.types.Panel,), attrs)


def _draw_bone_map_panel(layout, context):
    obj = _bone_map_armature(context)
    if obj is None:
        layout.label(text="Select the character", icon='INFO')
    else:
        draw_bone_map(layout, obj)


def _draw_bvh_panel(layout, context):
    if links.character_armature(context.active_object) is None:
        layout.label(text="Select the character", icon='INFO')
    draw_bvh(layout, context)


SUB_PANELS = []
for _parent in (COVERBAL_PT_view3d, COVERBAL_PT_sequencer):
    SUB_PANELS.append(_sub(_parent, "options", "Scene Options", draw_scene_options))
    SUB_PANELS.append(_sub(_parent, "bone_map", "Bone Map", _draw_bone_map_panel))
    if _parent is COVERBAL_PT_view3d:
        SUB_PANELS.append(_sub(_parent, "bvh", "BVH Motion", _draw_bvh_panel))
    SUB_PANELS.append(_sub(_parent, "train", "Train Model", draw_train))

CLASSES = (COVERBAL_UL_links, COVERBAL_PT_view3d, COVERBAL_PT_sequencer, *SUB_PANELS)


# ---- keeping the sidebar current ------------------------------------------------------------------------

_sound_counts = {}


@bpy.app.handlers.persistent
def _redraw_on_strip_change(scene, depsgraph=None):
    """The 3D viewport's sidebar is not redrawn when strips are added in the sequencer, so the + button's poll
    would stay stale (greyed) until something else redraws it: redraw our sidebars when the sound strips change."""
    key = tuple(sorted(s.name for s in compat.sound_strips(scene)))
    if _sound_counts.get(scene.name) == key:
        return
    _sound_counts[scene.name] = key
    wm = bpy.context.window_manager
    for window in (wm.windows if wm is not None else ()):
        for area in window.screen.areas:
            if area.type in ('VIEW_3D', 'SEQUENCE_EDITOR'):
                area.tag_redraw()


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.app.handlers.depsgraph_update_post.append(_redraw_on_strip_change)


def unregister():
    if _redraw_on_strip_change in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.remove(_redraw_on_strip_change)
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)

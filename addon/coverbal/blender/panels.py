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

TEXT_WIDTH = 34  # characters of a full-width label, where no region tells the real width (background, tests)
DEMO_MODEL_LABEL = "Demo (bundled)"
# Space a sidebar's panel takes from its region's width, in pixels at UI scale 1 (Blender's widget unit is 20): the
# tab strip, the panel's margins and the label's own padding; a box's padding; a label's icon. Checked by
# blender_tests/test_addon_gui.py, which looks for the ellipses Blender draws when a text does not fit.
SIDEBAR_CHROME = 20 + 2 * 12 + 26
BOX_PADDING = 2 * 8
ICON_WIDTH = 22


class COVERBAL_UL_links(bpy.types.UIList):
    """A row per link: the character first (its state as the icon), its speech strip second."""
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index=0):
        icon, _ = links.status(context.scene, item)
        strip = links.find_strip(context.scene, item)
        split = layout.split(factor=0.6, align=True)
        split.label(text=item.armature.name if item.armature else "(no rig)", icon=icon)
        split.label(text=strip.name if strip is not None else (item.strip or "(no strip)"))


class COVERBAL_UL_bone_map(bpy.types.UIList):
    """A row per training joint: its short name, the bone that follows it (greyed when none does)."""
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index=0):
        split = layout.split(factor=0.45, align=True)
        split.label(text=bonemap.joint_label(item.source))
        target = split.row()
        target.active = bool(item.target)
        target.label(text=item.target or "not driven")


def _draw_native_status(layout, context):
    ok, reason = native.available()
    if not ok:
        box = layout.box()
        box.alert = True
        col = box.column(align=True)
        col.label(text="Native module unavailable", icon='ERROR')
        _labels(col, context, reason, boxed=True)
    return ok


def _wrap(text, fits):
    """Lines of `text`, broken between words, each passing fits(line) unless a single word is too long."""
    lines, line = [], ""
    for w in text.split():
        longer = (line + " " + w).strip()
        if line and not fits(longer):
            lines.append(line)
            line = w
        else:
            line = longer
    return lines + ([line] if line else [])


def _labels(layout, context, text, icon='NONE', boxed=False):
    """`text` as labels wrapped to the sidebar's real width (the first line with `icon`), so none is cut."""
    measure = compat.text_measure(context)
    if measure is None:
        fits = lambda line: len(line) <= TEXT_WIDTH  # noqa: E731
    else:
        scale = context.preferences.system.ui_scale
        room = context.region.width - scale * (SIDEBAR_CHROME + (BOX_PADDING if boxed else 0) +
                                               (ICON_WIDTH if icon != 'NONE' else 0))
        fits = lambda line: measure(line) <= room  # noqa: E731
    col = layout.column(align=True)
    for k, line in enumerate(_wrap(text, fits)):
        col.label(text=line, icon=icon if k == 0 else ('BLANK1' if icon != 'NONE' else 'NONE'))
    return col


def _field_row(layout, label, factor=0.3):
    """A label column narrower than property split's 40 %, so names in the field keep their room."""
    split = layout.split(factor=factor, align=True)
    left = split.row()
    left.alignment = 'RIGHT'
    left.label(text=label)
    return split.row(align=True)


def _selected_link(context):
    s = context.scene.coverbal
    return s.links[s.link_index] if 0 <= s.link_index < len(s.links) else None


def draw_links(layout, context):
    """The speech workflow: what the main panel shows."""
    scene = context.scene
    s = scene.coverbal
    if compat.sequencer_scene_differs(context):  # Blender 5.0+: the sequencer may show another scene
        _labels(layout, context, "Strips come from scene '%s'" % scene.name, 'ERROR')
    layout.label(text="Speech Links")
    row = layout.row()
    row.template_list("COVERBAL_UL_links", "", s, "links", s, "link_index", rows=2)
    col = row.column(align=True)
    col.operator("coverbal.link_strip", icon='ADD', text="")
    col.operator("coverbal.unlink_strip", icon='REMOVE', text="")
    link = _selected_link(context)
    if not len(s.links):
        box = layout.box()
        _labels(box, context, "Start here: select the character, add a sound strip (Sequencer: Add > Sound), "
                "press +", 'INFO', boxed=True)
        return
    if link is None:
        layout.label(text="Select a link in the list", icon='INFO')
    else:
        col = layout.column(align=True)
        _field_row(col, "Rig").prop(link, "armature", text="")
        speech = _field_row(col, "Speech")
        if scene.sequence_editor:
            ed = scene.sequence_editor
            speech.prop_search(link, "strip", ed, "strips_all" if hasattr(ed, "strips_all") else "sequences_all",
                               text="", icon='SOUND')
        else:
            speech.prop(link, "strip", text="")
        row = _field_row(col, "Model")
        if link.model_path:
            row.prop(link, "model_path", text="")
            row.operator("coverbal.use_demo_model", text="", icon='X')
        else:  # an empty field means the bundled model: say so
            row.label(text=DEMO_MODEL_LABEL)
        row.operator("coverbal.pick_model", text="", icon='FILEBROWSER')
        col = layout.column()
        col.use_property_split = True
        col.use_property_decorate = False
        col.prop(link, "seed")
        col.prop(link, "gesture_amount", text="Gesturing", slider=True)  # "Gesture Amount" is cut at the default width
        col.prop(link, "beat_timing")
        icon, text = links.status(scene, link)
        _labels(layout, context, text, icon)
        channel = links.track_channel(scene, link)
        if channel > 0:
            layout.label(text="Gesture track: channel %d" % channel, icon='SEQ_STRIP_DUPLICATE')
    col = layout.column(align=True)
    col.scale_y = 1.3
    col.operator("coverbal.bake_gestures", icon='ARMATURE_DATA')
    row = layout.row(align=True)
    row.operator("coverbal.resynthesize", text="Resynthesize")
    row.operator("coverbal.bake_all", text="Bake All")
    layout.operator("coverbal.add_gesture_span", icon='ADD')
    row = layout.row(align=True)
    row.operator("coverbal.live_gestures", text="Live", icon='PLAY')
    row.prop(scene.coverbal, "live_record", text="Record", toggle=True, icon='REC')
    row = layout.row(align=True)
    row.prop(scene.coverbal, "live_source", text="")
    if scene.coverbal.live_source == 'MICROPHONE':
        row.prop(scene.coverbal, "live_device", text="", icon='SOUND')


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
    col.prop(s, "live_preset", text="Live")


def draw_bone_map(layout, context, obj):
    settings = obj.coverbal
    row = layout.row(align=True)
    row.label(text=bonemap.preset_short_label(settings.detected_preset) if settings.detected_preset else obj.name,
              icon='ARMATURE_DATA')
    row.operator("coverbal.auto_bone_map", text="", icon='AUTO')
    row.operator_menu_enum("coverbal.apply_bone_map_preset", "preset", text="", icon='PRESET')
    if not len(settings.bone_map):
        layout.label(text="Empty: press Auto to fill it", icon='INFO')
        return
    # A list of 'joint -> bone' rows, the selected row's bone edited below at the full width (a bone name is
    # usually longer than its joint's: it would be cut in a split row).
    layout.template_list("COVERBAL_UL_bone_map", "", settings, "bone_map", settings, "bone_map_index",
                         rows=min(len(settings.bone_map), 12))
    if 0 <= settings.bone_map_index < len(settings.bone_map):
        item = settings.bone_map[settings.bone_map_index]
        layout.prop_search(item, "target", obj.data, "bones", text="")
    if any(not item.target for item in settings.bone_map):
        _labels(layout, context, "An empty row is not driven. Hips (root) is left empty on purpose for rigs whose legs "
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
    _labels(layout, context, "A folder of BVH takes, each with its audio file", 'INFO')
    layout.operator("coverbal.train_model", icon='EXPERIMENTAL')


class _Main:
    bl_label = "Coverbal"
    bl_region_type = 'UI'
    bl_category = "Coverbal"

    def draw(self, context):
        _draw_native_status(self.layout, context)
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
        draw_bone_map(layout, context, obj)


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

CLASSES = (COVERBAL_UL_links, COVERBAL_UL_bone_map, COVERBAL_PT_view3d, COVERBAL_PT_sequencer, *SUB_PANELS)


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

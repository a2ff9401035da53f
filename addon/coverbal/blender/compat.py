# SPDX-License-Identifier: GPL-3.0-or-later
"""Blender version differences, in one place.

* Sequencer: ``sequences``/``sequences_all`` became ``strips``/``strips_all`` in 4.4 (old names gone in 5.0).
* Actions: 4.4 introduced slotted (layered) actions; ``action.fcurves`` is a legacy view of the first
  slot in 4.4 and is removed in 5.0, where F-curves live in layers[].strips[].channelbag(slot).
  ``Action.fcurve_ensure_for_datablock`` (4.4+) creates layer, strip, slot and channelbag as needed.
* NLA strips and animation data got ``action_slot`` (4.4+).
* ``new_effect`` takes ``frame_end`` up to 4.5 and ``length`` from 5.0 (read from the RNA signature).
* Sequencer channels have names (``sequence_editor.channels[i].name``) from 3.3; without them a
  gesture track is found by its channel number alone.
* Video output: 5.0 chooses ``image_settings.media_type = 'VIDEO'`` before ``file_format = 'FFMPEG'``.
* 5.0 gives each workspace a ``sequencer_scene`` that the sequencer shows; it may differ from the window's
  scene (context.scene), where the add-on looks for strips and characters (see sequencer_scene_differs).
Only Blender 3.4 is exercised by blender_tests here; the newer branches follow the documented APIs.
"""
import bpy

VERSION = bpy.app.version
HAS_SLOTTED_ACTIONS = VERSION >= (4, 4, 0)


# ---- sequencer ------------------------------------------------------------------------------------------

def strips_all(scene):
    """Every strip of the scene (meta-strip contents included); [] without a sequence editor."""
    ed = scene.sequence_editor
    if ed is None:
        return []
    if hasattr(ed, "strips_all"):
        return list(ed.strips_all)
    return list(ed.sequences_all)


def top_strips(scene):
    ed = scene.sequence_editor_create()
    return ed.strips if hasattr(ed, "strips") else ed.sequences


def sound_strips(scene):
    return [s for s in strips_all(scene) if s.type == 'SOUND']


def find_strip(scene, name):
    for s in strips_all(scene):
        if s.name == name:
            return s
    return None


def active_strip(scene):
    ed = scene.sequence_editor
    if ed is None:
        return None
    return getattr(ed, "active_strip", None)


def new_sound_strip(scene, name, filepath, channel=1, frame_start=1):
    return top_strips(scene).new_sound(name, filepath, channel, frame_start)


def new_color_strip(scene, name, channel, frame_start, frame_end):
    """A COLOR effect strip covering [frame_start, frame_end)."""
    strips = top_strips(scene)
    params = strips.bl_rna.functions["new_effect"].parameters.keys()
    if "length" in params:  # 5.0+
        return strips.new_effect(name, 'COLOR', channel, frame_start, length=frame_end - frame_start)
    return strips.new_effect(name, 'COLOR', channel, frame_start, frame_end=frame_end)


def channel_name(scene, channel):
    """The sequencer channel's name (3.3+: ``sequence_editor.channels[i].name``), '' where channels have none."""
    ed = scene.sequence_editor
    channels = getattr(ed, "channels", None) if ed is not None else None
    if channels is None or not 0 <= channel < len(channels):
        return ""
    return channels[channel].name


def set_channel_name(scene, channel, name):
    """Names a sequencer channel where Blender has channel names (3.3+); returns False where it has none."""
    channels = getattr(scene.sequence_editor_create(), "channels", None)
    if channels is None or not 0 <= channel < len(channels):
        return False
    channels[channel].name = name
    return True


def sequencer_scene_differs(context):
    """True on 5.0+ when the workspace's sequencer shows another scene than context.scene (the add-on
    links and bakes strips of context.scene, where the characters are)."""
    seq_scene = getattr(context, "sequencer_scene", None)
    return seq_scene is not None and seq_scene != context.scene


def strip_sound_offset(strip):
    """Seconds skipped inside the file at the strip's start (``sound_offset``, newer Blenders), else 0."""
    return float(getattr(strip, "sound_offset", 0.0))


# ---- actions --------------------------------------------------------------------------------------------

def assign_action(id_data, action, slot=None):
    """Makes `action` the active action of id_data (4.4+: with `slot`, else the slot Blender picked on
    assignment, else the first slot, created if the action has none)."""
    ad = id_data.animation_data_create()
    ad.action = action
    if HAS_SLOTTED_ACTIONS and action is not None:
        if slot is not None:
            ad.action_slot = slot
        elif getattr(ad, "action_slot", None) is None:
            slots = getattr(action, "slots", None)
            if slots is not None:
                if len(slots) == 0:
                    slots.new(id_type=id_data.id_type, name=id_data.name)
                ad.action_slot = slots[0]
    return ad


def action_slot(id_data):
    """The slot id_data's animation data uses (4.4+), else None."""
    ad = id_data.animation_data
    return getattr(ad, "action_slot", None) if ad is not None else None


def _channelbags(action):
    for layer in getattr(action, "layers", ()):
        for strip in layer.strips:
            for bag in getattr(strip, "channelbags", ()):
                yield bag


def _is_layered(action):
    # 4.4/4.5 keep action.fcurves as a view of the first slot; 5.0 removed it, so an empty action (no
    # layers yet) must not fall back to it there.
    return HAS_SLOTTED_ACTIONS and getattr(action, "layers", None) is not None and (
        len(action.layers) or not hasattr(action, "fcurves"))


def action_fcurves(action):
    """All F-curves of an action, whatever the Blender version."""
    if _is_layered(action):
        out = []
        for bag in _channelbags(action):
            out.extend(bag.fcurves)
        return out
    return list(action.fcurves)


def clear_fcurves(action):
    if _is_layered(action):
        for bag in _channelbags(action):
            for fc in list(bag.fcurves):
                bag.fcurves.remove(fc)
        return
    for fc in list(action.fcurves):
        action.fcurves.remove(fc)


def new_fcurve(action, id_data, data_path, index, group):
    """Creates an F-curve in `action` animating id_data (which has `action` assigned on 4.4+)."""
    if HAS_SLOTTED_ACTIONS and hasattr(action, "fcurve_ensure_for_datablock"):
        params = action.bl_rna.functions["fcurve_ensure_for_datablock"].parameters.keys()
        if "group_name" in params:  # 5.0+
            return action.fcurve_ensure_for_datablock(id_data, data_path, index=index, group_name=group)
        # 4.4/4.5: no group argument; the group goes into the channelbag holding the new F-curve.
        fc = action.fcurve_ensure_for_datablock(id_data, data_path, index=index)
        if group and fc.group is None:
            for bag in _channelbags(action):
                if bag.fcurves.find(data_path, index=index) == fc:
                    fc.group = bag.groups.get(group) or bag.groups.new(group)
                    break
        return fc
    return action.fcurves.new(data_path, index=index, action_group=group)


def new_nla_strip(track, name, start, action):
    strip = track.strips.new(name, int(start), action)
    if HAS_SLOTTED_ACTIONS and hasattr(strip, "action_slot") and len(getattr(action, "slots", ())):
        strip.action_slot = action.slots[0]
    return strip


# ---- misc -----------------------------------------------------------------------------------------------

def set_video_output(render):
    """Render output to an FFmpeg video (5.0+: the video media type first)."""
    settings = render.image_settings
    if "media_type" in settings.bl_rna.properties:
        settings.media_type = 'VIDEO'
    settings.file_format = 'FFMPEG'


def set_poll_message(cls, message):
    """Why an operator is greyed out (shown in its tooltip); Blender 3.0+."""
    if hasattr(cls, "poll_message_set"):
        cls.poll_message_set(message)


def text_measure(context):
    """A function giving a text's width in pixels as a sidebar label draws it (the UI font, its size in the
    preferences' label style, the UI scale), or None outside a drawn region (background, tests that stand in for
    a layout). Labels use the 'widget_label' style up to Blender 3.6 and the 'widget' style from 4.0."""
    if getattr(context, "region", None) is None:
        return None
    import blf
    prefs = context.preferences
    style = prefs.ui_styles[0]
    points = getattr(style, "widget_label", None) or style.widget
    size = points.points * prefs.system.ui_scale
    try:
        blf.size(0, size)
    except TypeError:  # 3.x before the dpi argument became optional
        blf.size(0, size, 72)
    return lambda text: blf.dimensions(0, text)[0]

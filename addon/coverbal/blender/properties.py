# SPDX-License-Identifier: GPL-3.0-or-later
"""Data saved in the .blend: bone maps on armature objects, strip links and bake settings on the scene."""
import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty,
                       PointerProperty, StringProperty)

from ..core import bonemap, native, retarget

BAKE_MODES = [
    ('ACTIVE', "Active Action", "Make the baked action the armature's active action (the previous one is "
     "stashed on a muted NLA track, not lost)"),
    ('NLA', "NLA Track", "Put the baked action on the armature's 'Coverbal' NLA track; the active action "
     "is left alone"),
]

PRESET_ITEMS = [(p.id, p.label, "Bone names of: " + p.label) for p in bonemap.RIG_PRESETS]


def _gesture_amount_range():
    """Gesture Amount's range as the native core defines it (crf/model.h); none where the module is missing (the
    panel then says why nothing can be baked)."""
    try:
        cb = native.load()
    except native.NativeModuleError:
        return {}
    return dict(min=float(cb.GESTURE_AMOUNT_MIN), max=float(cb.GESTURE_AMOUNT_MAX))


def _is_armature(_self, obj):
    return obj.type == 'ARMATURE'


def _strip_changed(link, context):
    # Picking another strip by name (the panel's search field) re-binds the link's identity to it.
    from . import links
    links.rebind_by_name(context.scene, link)


class CoverbalBoneMapItem(bpy.types.PropertyGroup):
    source: StringProperty(name="Joint", description="Joint of the training skeleton")
    target: StringProperty(name="Bone", description="Bone of this armature that follows the joint "
                           "(empty: not driven)")


class CoverbalArmatureSettings(bpy.types.PropertyGroup):
    bone_map: CollectionProperty(type=CoverbalBoneMapItem)
    bone_map_index: IntProperty()
    detected_preset: StringProperty(name="Preset", description="Preset the bone map was filled from")


class CoverbalStripLink(bpy.types.PropertyGroup):
    armature: PointerProperty(name="Armature", type=bpy.types.Object, poll=_is_armature,
                              description="Character that gestures to this strip")
    strip: StringProperty(name="Strip", description="Sound strip whose speech drives the character",
                          update=_strip_changed)
    uid: StringProperty(name="Link ID", options={'HIDDEN'},
                        description="Stable identity of the link (its gesture track and action refer to it)")
    strip_uid: StringProperty(name="Strip ID", options={'HIDDEN'},
                              description="Identity stored on the sound strip (custom property "
                                          "coverbal_strip_uid), so renaming the strip keeps the link")
    track_channel: IntProperty(name="Gesture Track", default=0, min=0, max=128,
                               description="Sequencer channel holding this link's gesture spans (0: none yet)")
    track_signature: StringProperty(options={'HIDDEN'}, description="Hash of the spans Coverbal last wrote")
    motion_signature: StringProperty(options={'HIDDEN'}, description="Hash of the track the motion was made from")
    baked_signature: StringProperty(options={'HIDDEN'}, description="Strip placement at the last bake")
    seed: IntProperty(name="Seed", default=0, min=0,
                      description="Variation: the same seed gives the same motion, another seed another choice of "
                                  "motion segments")
    # No FILE_PATH subtype: the sidebar draws its own picker (coverbal.pick_model: .cvb files, from the models
    # folder) and shows an empty field as the bundled demo model.
    model_path: StringProperty(name="Model", description="Gesture model file (.cvb); empty uses the bundled demo model")
    beat_timing: BoolProperty(name="Beat Timing", default=False,
                              description="Re-time each motion segment slightly (monotone, at most 25% faster or "
                                          "slower) so the arms speed up where the speech gets loud. Off by default: "
                                          "it makes motion follow loudness more closely than real speakers do")
    gesture_amount: FloatProperty(name="Gesture Amount", default=0.0, subtype='FACTOR', **_gesture_amount_range(),
                                  description="More (towards 1: always) or less (towards -1: never) gesturing than the "
                                              "speech model decides (0). Moves the expected share of gesture frames; "
                                              "the model still decides where. Used by Bake Gestures and Bake All")


_LIVE_PRESETS = []  # Blender keeps no reference to an items callback's list: this one lives as long as the add-on


def _live_preset_items(self, context):
    """The core's stream presets (STREAM_PRESETS, the default first), or just 'default' without the module."""
    try:
        names = list(native.load().STREAM_PRESETS)
    except native.NativeModuleError:
        names = ["default"]
    if [i[0] for i in _LIVE_PRESETS] != names:
        _LIVE_PRESETS[:] = [(n, n.capitalize(), "Live preset '%s' of the gesture model's stream (docs/streaming.md)" % n)
                            for n in names]
    return _LIVE_PRESETS


LIVE_SOURCES = [
    ('STRIP', "Sound Strip", "The selected link's sound strip, spoken as it plays"),
    ('MICROPHONE', "Microphone", "A sound input device: speak and the character gestures (runs until Esc)"),
]


def _input_device_names(self, context, edit_text):
    """The sound input devices there are (the search list of Live Device); none where they cannot be listed."""
    try:
        devices = native.load().input_devices()
    except (native.NativeModuleError, RuntimeError, ValueError):  # no module, no PortAudio, a build without it
        return []
    text = edit_text.lower()
    return [(d["name"], d["host_api"]) for d in devices if text in d["name"].lower()]


class CoverbalSceneSettings(bpy.types.PropertyGroup):
    links: CollectionProperty(type=CoverbalStripLink)
    link_index: IntProperty(name="Active Link", options={'HIDDEN'})
    bake_mode: EnumProperty(name="Result", items=BAKE_MODES, default='ACTIVE',
                            description="Where the baked action goes")
    face_forward: BoolProperty(name="Face Forward", default=True,
                               description="Remove the speaker's average heading so the character keeps "
                               "facing its own front")
    root_motion: BoolProperty(name="Root Motion", default=False,
                              description="Also move the hips as the speaker's did (scaled by hip "
                              "height); off keeps the character in place")
    plant_legs: BoolProperty(name="Keep Feet Planted", default=retarget.RetargetOptions.plant_legs,
                             description="Leave the hips unrotated when legs hang from them, so the feet stay "
                                         "where they are; the spine carries the lean")
    live_preset: EnumProperty(name="Latency", items=_live_preset_items,
                              description="Live Gestures: how far the motion may lag the speech (default: 0.40 s at 30 "
                                          "fps, low: 0.24 s with a few more label changes)")
    live_record: BoolProperty(name="Record", default=False,
                              description="Live Gestures: write what was seen as an action, as a bake would")
    live_source: EnumProperty(name="Live Source", items=LIVE_SOURCES, default='STRIP',
                              description="Live Gestures: where the speech comes from")
    live_device: StringProperty(name="Device", default="", search=_input_device_names,
                                description="Live Gestures from a microphone: the sound input device (empty: the "
                                            "system's default input)")
    fit_scene_range: BoolProperty(name="Fit Scene Range", default=True,
                                  description="Extend the scene's frame range on bake so playback covers "
                                              "the whole strip")
    bvh_path: StringProperty(name="BVH File", subtype='FILE_PATH',
                             description="Motion-capture take on the training skeleton")
    bvh_max_seconds: FloatProperty(name="Seconds", default=0.0, min=0.0,
                                   description="Bake only the first seconds of the take (0: all)")


CLASSES = (CoverbalBoneMapItem, CoverbalArmatureSettings, CoverbalStripLink, CoverbalSceneSettings)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Object.coverbal = PointerProperty(type=CoverbalArmatureSettings)
    bpy.types.Scene.coverbal = PointerProperty(type=CoverbalSceneSettings)


def unregister():
    del bpy.types.Scene.coverbal
    del bpy.types.Object.coverbal
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)

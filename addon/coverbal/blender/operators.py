# SPDX-License-Identifier: GPL-3.0-or-later
"""Operators. Heavy imports and the native module are loaded inside execute, not at registration, so the
add-on enables (and explains the problem in its panel) even when the native module does not fit."""
import os
import re
import time

import numpy as np

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from ..core import bonemap, models, native, pipeline, retarget, timing, training
from . import annotations, bake, compat, links
from ..core.jobs import JobCancelled
from .jobs import JobOperatorMixin, refuse_while_busy, report_internal_error
from .properties import BAKE_MODES, PRESET_ITEMS

# Errors the artist can act on: reported, never a traceback.
USER_ERRORS = (native.NativeModuleError, models.ModelError, pipeline.SourceError, pipeline.GenerationUnavailable,
               training.TrainingError,
               retarget.RetargetError, bake.BakeError)


def _active_armature(context):
    """The active character's armature: the active object's own, if it is the armature, its body or a part."""
    return links.character_armature(context.active_object)


def _poll_armature(cls, context):
    if refuse_while_busy(cls):
        return False
    if _active_armature(context) is None:
        compat.set_poll_message(cls, "Select an armature or the character's body first")
        return False
    return True


def _retarget_options(op):
    return retarget.RetargetOptions(face_forward=op.face_forward, root_motion=op.root_motion,
                                    plant_legs=op.plant_legs)


def _report_warnings(op, warnings, notes=()):
    for w in warnings[:5]:
        op.report({'WARNING'}, "Coverbal: " + w)
    if len(warnings) > 5:
        op.report({'WARNING'}, "Coverbal: %d more bone-map warnings" % (len(warnings) - 5))
    for n in notes:
        op.report({'INFO'}, "Coverbal: " + n)


# ---- bone map -----------------------------------------------------------------------------------------

class COVERBAL_OT_auto_bone_map(bpy.types.Operator):
    """Fill the bone map from the best-matching preset (training skeleton, GENEA, Rigify, Mixamo) and bone-name heuristics"""
    bl_idname = "coverbal.auto_bone_map"
    bl_label = "Auto Bone Map"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return _poll_armature(cls, context)

    def execute(self, context):
        obj = _active_armature(context)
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
        return _poll_armature(cls, context)

    def execute(self, context):
        obj = _active_armature(context)
        mapping = bonemap.preset_for_armature(self.preset, [b.name for b in obj.data.bones])
        bake.fill_bone_map(obj, mapping, self.preset)
        if not mapping:
            self.report({'WARNING'}, "Coverbal: no bone of preset '%s' exists in %s"
                        % (bonemap.preset_label(self.preset), obj.name))
        return {'FINISHED'}


# ---- BVH ----------------------------------------------------------------------------------------------

FRAME_START_SCENE = -1000000  # "not given": use the scene's start frame

class _ReportingJob(JobOperatorMixin):
    """A job whose USER_ERRORS end in an error report and a clean cancel; anything else is a bug, reported as an
    internal error (its traceback goes to a log file, not the console) and cancelled too."""

    def job_failed(self, context, error):
        if isinstance(error, USER_ERRORS):
            self.report({'ERROR'}, "Coverbal: %s" % error)
            return {'CANCELLED'}
        return report_internal_error(self, error, "running %s" % getattr(self, "bl_label", "a job"))


class COVERBAL_OT_bake_bvh(_ReportingJob, bpy.types.Operator):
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
        return _poll_armature(cls, context)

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
        obj = _active_armature(context)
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
            _report_warnings(self, result.warnings, result.notes)
            self.report({'INFO'}, "Coverbal: baked %d frames of %s onto %s (%d bones) as action '%s'"
                        % (result.rotations.shape[0], os.path.basename(path), obj.name, len(result.bone_names),
                           action.name))
            return {'FINISHED'}

        return self.run_job(context, work, finish, "bake-bvh", modal=modal)


# ---- sound strips -------------------------------------------------------------------------------------

_strip_items_cache = []


def _sound_strip_items(self, context):
    items = [(s.name, s.name, "Sound strip on channel %d" % s.channel) for s in compat.sound_strips(context.scene)]
    items = items or [('NONE', "(no sound strips)", "Add a sound strip in the Video Sequencer first")]
    # Blender keeps only pointers to these strings: hold a reference or the menu shows garbage.
    _strip_items_cache[:] = items
    return items


class COVERBAL_OT_link_strip(bpy.types.Operator):
    """Link the active armature to a sound strip (the active one, or pick one): its speech will drive the
    character's gestures"""
    bl_idname = "coverbal.link_strip"
    bl_label = "Link Sound Strip"
    bl_options = {'REGISTER', 'UNDO'}
    bl_property = "strip"

    strip: EnumProperty(name="Strip", items=_sound_strip_items)

    @classmethod
    def poll(cls, context):
        # Looks at the sequencer itself on every call (no cached state), so + turns on as soon as a strip exists.
        if _active_armature(context) is None:
            compat.set_poll_message(cls, "Select the character (its armature or its body) in the 3D viewport")
            return False
        if not compat.sound_strips(context.scene):
            compat.set_poll_message(cls, "The scene has no sound strip: add one (Video Sequencer: Add > Sound)")
            return False
        return True

    def invoke(self, context, event):
        active = compat.active_strip(context.scene)
        if active is not None and active.type == 'SOUND':
            self.strip = active.name
            return self.execute(context)
        context.window_manager.invoke_search_popup(self)
        return {'RUNNING_MODAL'}

    def execute(self, context):
        strip = compat.find_strip(context.scene, self.strip) if self.strip != 'NONE' else None
        if strip is None or strip.type != 'SOUND':
            self.report({'ERROR'}, "Coverbal: no sound strip named '%s'" % self.strip)
            return {'CANCELLED'}
        settings = context.scene.coverbal
        obj = _active_armature(context)
        for i, link in enumerate(settings.links):
            if link.armature == obj and links.find_strip(context.scene, link) == strip:
                settings.link_index = i
                return {'FINISHED'}
        link = settings.links.add()
        link.armature = obj
        links.bind(link, strip)
        settings.link_index = len(settings.links) - 1
        bake.ensure_bone_map(obj)
        return {'FINISHED'}


def _link_at(context, index):
    """The scene's link number `index` (-1: the selected one), or None."""
    s = context.scene.coverbal
    i = s.link_index if index < 0 else index
    return s.links[i] if 0 <= i < len(s.links) else None


class COVERBAL_OT_pick_model(bpy.types.Operator):
    """Choose the gesture model (.cvb) of the selected link"""
    bl_idname = "coverbal.pick_model"
    bl_label = "Choose Model"
    bl_options = {'REGISTER', 'UNDO'}

    filepath: StringProperty(name="Model File", subtype='FILE_PATH')
    filter_glob: StringProperty(default="*.cvb", options={'HIDDEN'})
    link_index: IntProperty(default=-1, options={'HIDDEN', 'SKIP_SAVE'})

    @classmethod
    def poll(cls, context):
        return _link_poll(cls, context, need_active=True)

    @staticmethod
    def start_path(link):
        """Where the file browser opens: the link's model, else the folder of the bundled models."""
        if link is not None and link.model_path:
            return bpy.path.abspath(link.model_path)
        return os.path.join(models.MODELS_DIR, "")

    def invoke(self, context, event):
        self.filepath = self.start_path(_link_at(context, self.link_index))
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def execute(self, context):
        link = _link_at(context, self.link_index)
        if link is None:
            self.report({'ERROR'}, "Coverbal: no link selected")
            return {'CANCELLED'}
        path = bpy.path.abspath(self.filepath)
        if not os.path.isfile(path):
            self.report({'ERROR'}, "Coverbal: model file not found: %s" % path)
            return {'CANCELLED'}
        demo = models.demo_model_path()
        link.model_path = "" if os.path.isfile(demo) and os.path.samefile(path, demo) else self.filepath
        return {'FINISHED'}


class COVERBAL_OT_use_demo_model(bpy.types.Operator):
    """Use the bundled demo model for the selected link (empties its Model field)"""
    bl_idname = "coverbal.use_demo_model"
    bl_label = "Use the Demo Model"
    bl_options = {'REGISTER', 'UNDO'}

    link_index: IntProperty(default=-1, options={'HIDDEN', 'SKIP_SAVE'})

    @classmethod
    def poll(cls, context):
        return _link_poll(cls, context, need_active=True)

    def execute(self, context):
        link = _link_at(context, self.link_index)
        if link is None:
            return {'CANCELLED'}
        link.model_path = ""
        return {'FINISHED'}


class COVERBAL_OT_unlink_strip(bpy.types.Operator):
    """Remove the selected link (its baked action and its gesture track stay in the file)"""
    bl_idname = "coverbal.unlink_strip"
    bl_label = "Remove Link"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        s = context.scene.coverbal
        if not (0 <= s.link_index < len(s.links)):
            compat.set_poll_message(cls, "No link selected")
            return False
        return True

    def execute(self, context):
        s = context.scene.coverbal
        s.links.remove(s.link_index)
        s.link_index = min(s.link_index, len(s.links) - 1)
        return {'FINISHED'}


def strip_request(scene, link):
    """GenerationRequest for a link (its model path resolved: the demo model when empty), or raises a USER_ERRORS
    exception saying what is wrong. Brings the link's stored strip identity and name up to date."""
    if link.armature is None:
        raise bake.BakeError("link has no armature")
    if link.armature.type != 'ARMATURE':
        raise bake.BakeError("'%s' is not an armature" % link.armature.name)
    strip = links.sync(scene, link)
    if strip is None:
        raise pipeline.SourceError("sound strip '%s' not found in scene '%s'" % (link.strip, scene.name))
    problem = links.sound_problem(strip)
    if problem:
        raise pipeline.SourceError("strip '%s': %s" % (strip.name, problem))
    muted = _muted(scene, strip)
    if muted is not None:
        raise pipeline.SourceError("strip '%s' is muted%s: unmute it to bake its speech" % (strip.name, muted))
    path = links.sound_path(strip)
    _check_audio_readable(path)
    t = timing.StripTiming(float(strip.frame_start), int(strip.frame_final_start), int(strip.frame_final_end),
                           timing.scene_fps(scene.render.fps, scene.render.fps_base),
                           compat.strip_sound_offset(strip))
    model = models.resolve_model_path(bpy.path.abspath(link.model_path) if link.model_path else "")
    return pipeline.GenerationRequest(strip.name, path, t, model, seed=int(link.seed),
                                      beat_timing=bool(link.beat_timing), gesture_amount=float(link.gesture_amount))


def _muted(scene, strip):
    """None if the strip plays, else '' (the strip is muted) or ' (its channel N is muted)': a muted strip is
    silent in Blender, so it is not baked either."""
    if strip.mute:
        return ""
    ed = scene.sequence_editor
    channels = getattr(ed, "channels", None) if ed is not None else None  # 3.3+
    if channels is not None and 0 <= strip.channel < len(channels) and channels[strip.channel].mute:
        return " (its channel %d is muted)" % strip.channel
    return None


def scene_retarget_options(scene):
    """The scene-wide retarget settings (Face Forward, Root Motion) every link's bake uses."""
    return retarget.RetargetOptions(face_forward=scene.coverbal.face_forward, root_motion=scene.coverbal.root_motion,
                                    plant_legs=scene.coverbal.plant_legs)


def _check_audio_readable(path):
    """Blender's reader (ffmpeg) is the widest; if it cannot open the file nothing can. Where this Blender has no
    `aud` module (Debian 13's Blender, PyPI's bpy 4.2) the native reader (libsndfile) decides, naming the file."""
    try:
        import aud
    except ImportError:
        try:
            native.load().audio_file_info(path)
        except ValueError as e:  # InputError: names the file and the problem
            raise pipeline.SourceError("cannot read audio file (this Blender %s has no 'aud' module, so "
                                       "Coverbal's own reader was used): %s" % (bpy.app.version_string, e)) from e
        return
    try:
        aud.Sound(path).specs
    except aud.error as e:
        raise pipeline.SourceError("cannot read audio file %s: %s" % (path, e)) from e


def _decode_request_audio(request):
    """Fills request.samples with the strip's audible samples. Decoding uses Blender's aud (every format ffmpeg
    reads; the native reader where there is no aud), on the main thread. Raises a USER_ERRORS exception."""
    samples, rate = bake.decode_audio(request.audio_path, 16000)
    first, end = request.timing.sample_range(rate, len(samples))
    request.samples = samples[first:end]
    request.sample_rate = rate
    request.audio_warnings = pipeline.audio_file_warnings(request.audio_path)


EDITED_TRACK_ITEMS = [
    ('ASK', "Ask", "In the sidebar: ask first. From scripts: keep the edits (and warn)"),
    ('KEEP', "Keep My Edits", "Keep the edited gesture track and rebuild the motion from it (as Resynthesize)"),
    ('REPLACE', "Replace", "Run the speech model again and replace the edited gesture track"),
]


class _LinkPlan:
    """One link's bake, prepared on the main thread: the request (audio decoded), what to do with the gesture
    track (labels None: generate a new one from the speech; else resynthesize from these labels)."""

    def __init__(self, link, request, options, mode, labels=None, kept_edit=False):
        self.uid = link.uid
        self.armature = link.armature.name
        self.request = request
        self.options = options
        self.mode = mode
        self.labels = labels
        self.kept_edit = kept_edit

    def work(self, progress):
        if self.labels is None:
            return pipeline.generate_for_strip(self.request, progress)
        return pipeline.resynthesize_for_strip(self.request, self.labels, progress)


def _plan_link(context, link, edited_track='REPLACE', resynthesize=False):
    """Validates a link and prepares its bake (raises a USER_ERRORS exception): Resynthesize, or Bake Gestures,
    which keeps an edited track (resynthesizes from it) unless edited_track is REPLACE."""
    scene = context.scene
    native.load()
    request = strip_request(scene, link)
    kept = False
    labels = None
    if not resynthesize and edited_track != 'REPLACE' and links.track_edited(scene, link):
        resynthesize = kept = True
    if resynthesize:
        if not links.has_track(scene, link):
            raise pipeline.SourceError("strip '%s' has no gesture track yet (for %s); press Bake Gestures first"
                                       % (request.strip_name, link.armature.name))
        labels = links.read_track(scene, link, request.timing.frame_final_start, request.timing.frame_count)
    if labels is None or request.beat_timing:  # the timing comes from the speech: decode it as a bake does
        _decode_request_audio(request)
    return _LinkPlan(link, request, scene_retarget_options(scene), scene.coverbal.bake_mode, labels, kept)


def _adopt_action(obj, link, strip):
    """The action this link baked onto obj before, renamed '<armature>: <strip>' and re-tagged if needed: found
    by the link's source key, by the legacy key (the strip's name), or, on a copy of an armature (Shift+D), the
    copy of the original's action the copy carries (so it is reused, not left as an orphan). None if new."""
    key = links.source_key(link)
    action = bake.find_own_action(key, obj.name) or bake.find_own_action("strip:" + strip.name, obj.name)
    if action is None:
        ad = obj.animation_data
        candidates = [ad.action] if ad is not None and ad.action is not None else []
        if ad is not None:
            candidates += [s.action for t in ad.nla_tracks if t.name == bake.NLA_TRACK_NAME for s in t.strips]
        for candidate in candidates:
            if candidate is None or candidate.get(bake.ACTION_SOURCE_KEY) not in (key, "strip:" + strip.name):
                continue
            owner = bpy.data.objects.get(candidate.get(bake.ACTION_ARMATURE_KEY, ""))
            owner_ad = owner.animation_data if owner is not None and owner != obj else None
            shared = owner_ad is not None and (owner_ad.action == candidate or any(
                s.action == candidate for t in owner_ad.nla_tracks for s in t.strips))
            if not shared:
                action = candidate
                break
    if action is not None:
        action[bake.ACTION_SOURCE_KEY] = key
        action[bake.ACTION_ARMATURE_KEY] = obj.name
        name = links.action_name(obj, strip.name)
        if not re.fullmatch(re.escape(name) + r"(\.\d{3})?", action.name):  # keep a .001 Blender gave it
            action.name = name
    return action


def _fit_scene_range(scene, strip):
    """Extends the scene's frame range to cover the strip; returns True if it changed."""
    first, last = int(strip.frame_final_start), int(strip.frame_final_end) - 1
    changed = False
    if scene.frame_end < last:
        scene.frame_end = last
        changed = True
    if scene.frame_start > first:
        scene.frame_start = max(0, first)
        changed = True
    return changed


def _apply_plan(op, context, plan, motion):
    """Main thread, after the job: bakes the motion, writes the gesture track (after generation), records the
    link's state. Returns the action; raises a USER_ERRORS exception."""
    scene = context.scene
    _, link = links.find_link(scene, plan.uid)
    if link is None or link.armature is None:
        raise bake.BakeError("the link of %s was removed during the bake" % plan.armature)
    strip = links.find_strip(scene, link)
    if strip is None:
        raise pipeline.SourceError("sound strip '%s' was removed during the bake" % plan.request.strip_name)
    obj = link.armature
    _adopt_action(obj, link, strip)
    first = plan.request.timing.frame_final_start
    action, result = bake.bake_motion(obj, motion, first, links.action_name(obj, strip.name), links.source_key(link),
                                      plan.mode, plan.options)
    if plan.labels is None:
        if motion.gesture_labels is not None:
            links.write_track(scene, link, strip, motion.gesture_labels, first, motion.label_names)
    else:
        links.ensure_track_channel(scene, link, strip)  # names the channel after the (maybe renamed) armature
    link.motion_signature = annotations.channel_signature(scene, links.track_channel(scene, link))
    links.mark_baked(scene, link, strip)
    if scene.coverbal.fit_scene_range and _fit_scene_range(scene, strip):
        op.report({'INFO'}, "Coverbal: scene range set to %d-%d to cover '%s'" % (scene.frame_start, scene.frame_end,
                                                                                  strip.name))
    for w in plan.request.audio_warnings:  # e.g. a sound file shorter than its header says
        op.report({'WARNING'}, "Coverbal: " + w)
    _report_warnings(op, result.warnings, result.notes)
    return action


def _link_poll(cls, context, need_active):
    if refuse_while_busy(cls):
        return False
    s = context.scene.coverbal
    if not len(s.links):
        compat.set_poll_message(cls, "Link an armature to a sound strip first (+ in Speech Links)")
        return False
    if need_active and not (0 <= s.link_index < len(s.links)):
        compat.set_poll_message(cls, "Select a link in the list")
        return False
    return True


class _LinkJob(_ReportingJob):
    """A job on one strip link: `link_index` (-1: the selected link). Subclasses implement _plan(context, link).
    From the sidebar (invoke) it runs as a modal job (Esc cancels), from scripts (execute) synchronously."""

    _interactive = False

    @classmethod
    def poll(cls, context):
        return _link_poll(cls, context, need_active=True)

    def _link(self, context):
        return _link_at(context, self.link_index)

    def invoke(self, context, event):
        self._interactive = True
        return self._start(context)

    def execute(self, context):
        return self._start(context)

    def _start(self, context):
        link = self._link(context)
        if link is None:
            self.report({'ERROR'}, "Coverbal: no such link")
            return {'CANCELLED'}
        try:
            plan = self._plan(context, link)
        except USER_ERRORS as e:
            self.report({'ERROR'}, "Coverbal: %s" % e)
            return {'CANCELLED'}

        def finish(ctx, motion):
            try:
                action = _apply_plan(self, ctx, plan, motion)
            except USER_ERRORS as e:
                self.report({'ERROR'}, "Coverbal: %s" % e)
                return {'CANCELLED'}
            self._done(plan, action)
            return {'FINISHED'}

        return self.run_job(context, plan.work, finish, self.bl_idname, modal=self._interactive)


def _edited_warning(plan):
    return ("Coverbal: the gesture track of %s on '%s' was edited: kept the edits and rebuilt the motion from them "
            "(Replace runs the speech model again)" % (plan.armature, plan.request.strip_name))


class COVERBAL_OT_bake_gestures(_LinkJob, bpy.types.Operator):
    """Generate gestures from the linked sound strip's speech and bake them onto its armature as a new action
    (an edited gesture track is kept unless you choose to replace it)"""
    bl_idname = "coverbal.bake_gestures"
    bl_label = "Bake Gestures"
    bl_options = {'REGISTER', 'UNDO'}

    link_index: IntProperty(name="Link", default=-1, options={'HIDDEN', 'SKIP_SAVE'},
                            description="Link to bake (-1: the selected one)")
    edited_track: EnumProperty(name="Edited Track", items=EDITED_TRACK_ITEMS, default='ASK', options={'SKIP_SAVE'},
                               description="What to do when the artist edited the gesture track since the last bake")
    track_was_edited: BoolProperty(options={'HIDDEN', 'SKIP_SAVE'},
                                   description="The track was edited when the bake started (what the redo panel says)")

    @classmethod
    def poll(cls, context):
        if not _link_poll(cls, context, need_active=True):
            return False
        s = context.scene.coverbal
        link = s.links[s.link_index]
        strip = links.find_strip(context.scene, link)
        problem = ("sound strip '%s' not found" % link.strip) if strip is None else links.sound_problem(strip)
        if link.armature is not None and problem:  # read-only checks; no armature is reported when baking
            compat.set_poll_message(cls, "Cannot bake: %s" % problem)
            return False
        return True

    def invoke(self, context, event):
        self._interactive = True
        link = self._link(context)
        if self.edited_track == 'ASK' and link is not None and links.track_edited(context.scene, link):
            self.edited_track = 'KEEP'
            self.track_was_edited = True
            return context.window_manager.invoke_props_dialog(self, width=320)
        return self._start(context)

    def draw(self, context):  # the dialog invoke shows for an edited track, and the redo panel after the bake
        layout = self.layout
        if not self.track_was_edited:  # nothing to choose: the track is what the last bake wrote
            layout.label(text="Baked from the speech", icon='CHECKMARK')
            return
        layout.label(text="The gesture track was edited.", icon='GREASEPENCIL')
        col = layout.column(align=True)
        col.prop_enum(self, "edited_track", 'KEEP')
        col.prop_enum(self, "edited_track", 'REPLACE')

    def _plan(self, context, link):
        # Seen before the bake (a redo undoes the bake first, so it sees the same track again).
        self.track_was_edited = links.track_edited(context.scene, link)
        return _plan_link(context, link, self.edited_track)

    def _done(self, plan, action):
        if plan.kept_edit and self.edited_track == 'ASK':
            self.report({'WARNING'}, _edited_warning(plan))
        how = "from the edited gesture track" if plan.kept_edit else "from the speech"
        self.report({'INFO'}, "Coverbal: baked '%s' onto %s %s as action '%s'" % (plan.request.strip_name,
                                                                                  plan.armature, how, action.name))


class COVERBAL_OT_resynthesize(_LinkJob, bpy.types.Operator):
    """Rebuild the selected link's motion from its gesture track (every colour strip in its Gestures channel),
    without running the speech model again"""
    bl_idname = "coverbal.resynthesize"
    bl_label = "Resynthesize"
    bl_options = {'REGISTER', 'UNDO'}

    link_index: IntProperty(name="Link", default=-1, options={'HIDDEN', 'SKIP_SAVE'},
                            description="Link to resynthesize (-1: the selected one)")

    def _plan(self, context, link):
        return _plan_link(context, link, resynthesize=True)

    def _done(self, plan, action):
        self.report({'INFO'}, "Coverbal: resynthesized '%s' on %s from its gesture track (%d of %d frames gesture)"
                    % (plan.request.strip_name, plan.armature, int(np.count_nonzero(plan.labels)), len(plan.labels)))


# ---- Bake All's steps (also what coverbal bake runs in each file: blender/batch.py) --------------------

class LinkOutcome:
    """One link through Bake All: its plan, the generated motion or the error, then the baked action."""

    def __init__(self, plan, motion=None, error=None, seconds=0.0):
        self.plan, self.motion, self.error, self.seconds = plan, motion, error, seconds
        self.action = None


def plan_links(context, all_links, edited_track, on_error):
    """Bake All's first step, on the main thread: a plan per link (audio decoded); on_error(link, error) for
    each link that cannot be baked (a USER_ERRORS exception)."""
    plans = []
    for link in all_links:
        try:
            plans.append(_plan_link(context, link, edited_track))
        except USER_ERRORS as e:
            on_error(link, e)
    return plans


def generate_plans(plans, progress):
    """Bake All's job (no bpy: runs on the worker thread): the plans generated one after the other, progress
    scaled over them. Returns a LinkOutcome per plan; raises JobCancelled when progress says stop."""
    out = []
    count = len(plans)
    for i, plan in enumerate(plans):
        stage = "%s (%d of %d)" % (plan.armature, i + 1, count)

        def scaled(fraction, text="", i=i, stage=stage):
            return progress((i + fraction) / count, "%s: %s" % (stage, text) if text else stage)
        start = time.perf_counter()
        try:
            out.append(LinkOutcome(plan, plan.work(scaled), seconds=time.perf_counter() - start))
        except USER_ERRORS as e:
            if not progress((i + 1.0) / count, stage):
                raise JobCancelled() from e
            out.append(LinkOutcome(plan, error=e, seconds=time.perf_counter() - start))
    return out


def apply_generated(op, context, outcomes, edited_track):
    """Bake All's last step, on the main thread: bakes each generated motion (op.report gets the warnings);
    sets outcome.action, or outcome.error for a link that fails here. Returns the outcomes."""
    for outcome in outcomes:
        if outcome.error is not None:
            continue
        start = time.perf_counter()
        try:
            outcome.action = _apply_plan(op, context, outcome.plan, outcome.motion)
            if outcome.plan.kept_edit and edited_track == 'ASK':
                op.report({'WARNING'}, _edited_warning(outcome.plan))
        except USER_ERRORS as e:
            outcome.error = e
        outcome.seconds += time.perf_counter() - start
    return outcomes


class _BakeAllFlow(_ReportingJob):
    """Bake All: every link prepared on the main thread, generated one after the other in one job (modal from
    the sidebar: progress in the status bar, Esc cancels and nothing is baked), then baked on the main thread."""

    _interactive = False

    def _edited_links(self, context):
        return [l for l in context.scene.coverbal.links if l.armature is not None and
                links.track_edited(context.scene, l)]

    def _start(self, context):
        all_links = list(context.scene.coverbal.links)
        plans = plan_links(context, all_links, self.edited_track,
                           lambda link, e: self.report({'ERROR'}, "Coverbal: %s" % e))
        if not plans:
            self.report({'ERROR'}, "Coverbal: none of %d links could be baked" % len(all_links))
            return {'CANCELLED'}

        def finish(ctx, results):
            baked = 0
            for outcome in apply_generated(self, ctx, results, self.edited_track):
                if outcome.error is None:
                    baked += 1
                else:
                    self.report({'ERROR'}, "Coverbal: %s" % outcome.error)
            total = len(all_links)
            if baked == 0:
                self.report({'ERROR'}, "Coverbal: none of %d links could be baked" % total)
                return {'CANCELLED'}
            self.report({'INFO'}, "Coverbal: baked %d of %d links" % (baked, total))
            return {'FINISHED'}

        return self.run_job(context, lambda progress: generate_plans(plans, progress), finish, "bake-all",
                            modal=self._interactive)


class COVERBAL_OT_bake_all(_BakeAllFlow, bpy.types.Operator):
    """Bake gestures for every link of the scene, in the background (Esc cancels); edited gesture tracks are kept
    unless you choose to replace them"""
    bl_idname = "coverbal.bake_all"
    bl_label = "Bake All"
    bl_options = {'REGISTER', 'UNDO'}

    edited_track: EnumProperty(name="Edited Tracks", items=EDITED_TRACK_ITEMS, default='ASK', options={'SKIP_SAVE'},
                               description="What to do with gesture tracks the artist edited since the last bake")

    @classmethod
    def poll(cls, context):
        return _link_poll(cls, context, need_active=False)

    def invoke(self, context, event):
        self._interactive = True
        if self.edited_track == 'ASK' and self._edited_links(context):
            self.edited_track = 'KEEP'
            return context.window_manager.invoke_props_dialog(self, width=320)
        return self._start(context)

    def draw(self, context):
        layout = self.layout
        names = ", ".join(l.armature.name for l in self._edited_links(context))
        layout.label(text="Edited tracks: %s" % names, icon='GREASEPENCIL')
        col = layout.column(align=True)
        col.prop_enum(self, "edited_track", 'KEEP')
        col.prop_enum(self, "edited_track", 'REPLACE')

    def execute(self, context):
        return self._start(context)


class COVERBAL_OT_add_gesture_span(bpy.types.Operator):
    """Add a gesture span to the selected link's gesture track, at the playhead (or over the preview range)"""
    bl_idname = "coverbal.add_gesture_span"
    bl_label = "Add Gesture Span"
    bl_options = {'REGISTER', 'UNDO'}

    link_index: IntProperty(name="Link", default=-1, options={'HIDDEN', 'SKIP_SAVE'},
                            description="Link whose track gets the span (-1: the selected one)")
    frame_start: IntProperty(name="Start", default=FRAME_START_SCENE, options={'SKIP_SAVE'},
                             description="First frame of the span (default: the playhead)")
    seconds: FloatProperty(name="Seconds", default=1.0, min=0.04, soft_max=10.0,
                           description="Length of the span (ignored when a preview range gives the frames)")
    level: IntProperty(name="Level", default=1, min=1, max=9,
                       description="Label of the span: 1 = gesture; models with activity levels have more")

    @classmethod
    def poll(cls, context):
        return _link_poll(cls, context, need_active=True)

    def execute(self, context):
        scene = context.scene
        link = _link_at(context, self.link_index)
        if link is None:
            self.report({'ERROR'}, "Coverbal: no such link")
            return {'CANCELLED'}
        strip = links.sync(scene, link)
        if strip is None:
            self.report({'ERROR'}, "Coverbal: sound strip '%s' not found" % link.strip)
            return {'CANCELLED'}
        if self.frame_start != FRAME_START_SCENE:
            first = self.frame_start
            end = first + max(1, int(round(self.seconds * timing.scene_fps(scene.render.fps, scene.render.fps_base))))
        elif scene.use_preview_range:
            first, end = scene.frame_preview_start, scene.frame_preview_end + 1
        else:
            first = scene.frame_current
            end = first + max(1, int(round(self.seconds * timing.scene_fps(scene.render.fps, scene.render.fps_base))))
        asked = (first, end - 1)
        first = max(first, int(strip.frame_final_start))
        end = min(end, int(strip.frame_final_end))
        if end <= first:
            self.report({'ERROR'}, "Coverbal: frames %d-%d are outside '%s' (frames %d-%d); move the playhead onto "
                        "the speech" % (asked[0], asked[1], strip.name, strip.frame_final_start,
                                        strip.frame_final_end - 1))
            return {'CANCELLED'}
        try:
            span = links.add_span(scene, link, strip, first, end, self.level)
        except ValueError as e:
            self.report({'ERROR'}, "Coverbal: %s" % e)
            return {'CANCELLED'}
        self.report({'INFO'}, "Coverbal: gesture span %d-%d added to '%s' (channel %d); press Resynthesize"
                    % (first, end - 1, links.track_name(link), span.channel))
        return {'FINISHED'}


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


class COVERBAL_OT_train_model(_ReportingJob, bpy.types.Operator):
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


CLASSES = (COVERBAL_OT_auto_bone_map, COVERBAL_OT_apply_preset, COVERBAL_OT_bake_bvh, COVERBAL_OT_link_strip,
           COVERBAL_OT_unlink_strip, COVERBAL_OT_pick_model, COVERBAL_OT_use_demo_model, COVERBAL_OT_bake_gestures,
           COVERBAL_OT_bake_all, COVERBAL_OT_resynthesize, COVERBAL_OT_add_gesture_span, COVERBAL_OT_train_model)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)

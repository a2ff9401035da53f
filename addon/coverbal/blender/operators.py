# SPDX-License-Identifier: GPL-3.0-or-later
"""Operators. Heavy imports and the native module are loaded inside execute, not at registration, so the
add-on enables (and explains the problem in its panel) even when the native module does not fit."""
import os

import numpy as np

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from ..core import bonemap, models, native, pipeline, retarget, timing, training
from . import annotations, bake, compat
from .jobs import JobOperatorMixin
from .properties import BAKE_MODES, PRESET_ITEMS

# Errors the artist can act on: reported, never a traceback.
USER_ERRORS = (native.NativeModuleError, models.ModelError, pipeline.SourceError, pipeline.GenerationUnavailable,
               training.TrainingError,
               retarget.RetargetError, bake.BakeError)


def _active_armature(context):
    obj = context.active_object
    return obj if obj is not None and obj.type == 'ARMATURE' else None


def _poll_armature(cls, context):
    if _active_armature(context) is None:
        compat.set_poll_message(cls, "Select an armature (the character) as the active object")
        return False
    return True


def _retarget_options(op):
    return retarget.RetargetOptions(face_forward=op.face_forward, root_motion=op.root_motion)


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
    """A job whose USER_ERRORS end in an error report and a clean cancel; anything else is a bug and raises."""

    def job_failed(self, context, error):
        if isinstance(error, USER_ERRORS):
            self.report({'ERROR'}, "Coverbal: %s" % error)
            return {'CANCELLED'}
        raise error


class _LinkJob(_ReportingJob):
    """A job on one strip link: `link_index` (-1: the selected link). Subclasses implement
    _run(context, link, modal); invoke runs it as a modal job, execute synchronously."""

    @classmethod
    def poll(cls, context):
        return _link_poll(cls, context, need_active=True)

    def _link(self, context):
        s = context.scene.coverbal
        i = s.link_index if self.link_index < 0 else self.link_index
        return s.links[i] if 0 <= i < len(s.links) else None

    def _start(self, context, modal):
        link = self._link(context)
        if link is None:
            self.report({'ERROR'}, "Coverbal: no such link")
            return {'CANCELLED'}
        return self._run(context, link, modal)

    def invoke(self, context, event):
        return self._start(context, modal=True)

    def execute(self, context):
        return self._start(context, modal=False)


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
    """Link the active armature to a sound strip: its speech will drive the character's gestures"""
    bl_idname = "coverbal.link_strip"
    bl_label = "Link Sound Strip"
    bl_options = {'REGISTER', 'UNDO'}
    bl_property = "strip"

    strip: EnumProperty(name="Strip", items=_sound_strip_items)

    @classmethod
    def poll(cls, context):
        if not _poll_armature(cls, context):
            return False
        if not compat.sound_strips(context.scene):
            compat.set_poll_message(cls, "The scene has no sound strip: add one in the Video Sequencer")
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
        if self.strip == 'NONE' or compat.find_strip(context.scene, self.strip) is None:
            self.report({'ERROR'}, "Coverbal: no sound strip named '%s'" % self.strip)
            return {'CANCELLED'}
        settings = context.scene.coverbal
        obj = _active_armature(context)
        for i, link in enumerate(settings.links):
            if link.armature == obj and link.strip == self.strip:
                settings.link_index = i
                return {'FINISHED'}
        link = settings.links.add()
        link.armature = obj
        link.strip = self.strip
        settings.link_index = len(settings.links) - 1
        bake.ensure_bone_map(obj)
        return {'FINISHED'}


class COVERBAL_OT_unlink_strip(bpy.types.Operator):
    """Remove the selected armature-strip link (baked actions stay)"""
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
    exception saying what is wrong."""
    if link.armature is None:
        raise bake.BakeError("link has no armature")
    if link.armature.type != 'ARMATURE':
        raise bake.BakeError("'%s' is not an armature" % link.armature.name)
    strip = compat.find_strip(scene, link.strip)
    if strip is None:
        raise pipeline.SourceError("sound strip '%s' not found in scene '%s'" % (link.strip, scene.name))
    if strip.type != 'SOUND' or strip.sound is None:
        raise pipeline.SourceError("strip '%s' is not a sound strip with a sound file" % strip.name)
    path = bpy.path.abspath(strip.sound.filepath, library=strip.sound.library) if strip.sound.filepath else ""
    if strip.sound.packed_file is not None:
        raise pipeline.SourceError("strip '%s' uses packed audio; unpack it to a file first" % strip.name)
    if not path or not os.path.isfile(path):
        raise pipeline.SourceError("sound file of strip '%s' not found: %s" % (strip.name, path or "(no path)"))
    _check_audio_readable(path)
    t = timing.StripTiming(float(strip.frame_start), int(strip.frame_final_start), int(strip.frame_final_end),
                           timing.scene_fps(scene.render.fps, scene.render.fps_base),
                           compat.strip_sound_offset(strip))
    model = models.resolve_model_path(bpy.path.abspath(link.model_path) if link.model_path else "")
    return pipeline.GenerationRequest(strip.name, path, t, model, seed=int(link.seed),
                                      beat_timing=bool(link.beat_timing))


def scene_retarget_options(scene):
    """The scene-wide retarget settings (Face Forward, Root Motion) every link's bake uses."""
    return retarget.RetargetOptions(face_forward=scene.coverbal.face_forward, root_motion=scene.coverbal.root_motion)


def _prepare_link(op, context, link):
    """(request, retarget options, bake mode) for a link, validated on the main thread; None after reporting
    the problem to the artist."""
    scene = context.scene
    try:
        native.load()
        request = strip_request(scene, link)
    except USER_ERRORS as e:
        op.report({'ERROR'}, "Coverbal: %s" % e)
        return None
    return request, scene_retarget_options(scene), scene.coverbal.bake_mode


def _check_audio_readable(path):
    """Blender's reader (ffmpeg) is the widest; if it cannot open the file nothing can."""
    import aud
    try:
        aud.Sound(path).specs
    except aud.error as e:
        raise pipeline.SourceError("cannot read audio file %s: %s" % (path, e)) from e


def _decode_request_audio(op, request):
    """Fills request.samples with the strip's audible samples. Decoding uses Blender's aud (every format ffmpeg
    reads), so it runs on the main thread. Returns False after reporting an error."""
    try:
        samples, rate = bake.decode_audio_with_aud(request.audio_path, 16000)
    except USER_ERRORS as e:
        op.report({'ERROR'}, "Coverbal: %s" % e)
        return False
    first, end = request.timing.sample_range(rate, len(samples))
    request.samples = samples[first:end]
    request.sample_rate = rate
    return True


def _bake_link(op, context, link, modal=False):
    """Validates, generates and bakes one link; returns the operator result set."""
    prepared = _prepare_link(op, context, link)
    if prepared is None or not _decode_request_audio(op, prepared[0]):
        return {'CANCELLED'}
    request, options, mode = prepared
    obj = link.armature

    def work(progress):
        return pipeline.generate_for_strip(request, progress)

    def finish(ctx, motion):
        action, result = bake.bake_motion(obj, motion, request.timing.frame_final_start, request.strip_name,
                                          "strip:" + request.strip_name, mode, options)
        strip = compat.find_strip(ctx.scene, request.strip_name)
        if motion.gesture_labels is not None and strip is not None:
            annotations.write_gesture_track(ctx.scene, strip, motion.gesture_labels, request.timing.frame_final_start,
                                            motion.label_names)
        _report_warnings(op, result.warnings, result.notes)
        op.report({'INFO'}, "Coverbal: baked '%s' onto %s as action '%s'" % (request.strip_name, obj.name,
                                                                             action.name))
        return {'FINISHED'}

    return op.run_job(context, work, finish, "bake-strip", modal=modal)


def _link_poll(cls, context, need_active):
    s = context.scene.coverbal
    if not len(s.links):
        compat.set_poll_message(cls, "Link an armature to a sound strip first")
        return False
    if need_active and not (0 <= s.link_index < len(s.links)):
        compat.set_poll_message(cls, "Select a link in the list")
        return False
    return True


class COVERBAL_OT_bake_gestures(_LinkJob, bpy.types.Operator):
    """Generate gestures from the linked sound strip's speech and bake them onto its armature as a new action"""
    bl_idname = "coverbal.bake_gestures"
    bl_label = "Bake Gestures"
    bl_options = {'REGISTER', 'UNDO'}

    link_index: IntProperty(name="Link", default=-1, description="Link to bake (-1: the selected one)")

    def _run(self, context, link, modal):
        return _bake_link(self, context, link, modal=modal)


class COVERBAL_OT_bake_all(bpy.types.Operator):
    """Bake gestures for every armature-strip link of the scene"""
    bl_idname = "coverbal.bake_all"
    bl_label = "Bake All"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return _link_poll(cls, context, need_active=False)

    def execute(self, context):
        baked = 0
        links = list(context.scene.coverbal.links)
        for link in links:
            runner = _LinkRunner(self)
            if 'FINISHED' in _bake_link(runner, context, link):
                baked += 1
        if baked == 0:
            self.report({'ERROR'}, "Coverbal: none of %d links could be baked" % len(links))
            return {'CANCELLED'}
        self.report({'INFO'}, "Coverbal: baked %d of %d links" % (baked, len(links)))
        return {'FINISHED'}


class _LinkRunner(_ReportingJob):
    """Runs one link of Bake All synchronously, forwarding reports to the Bake All operator."""

    def __init__(self, op):
        self._op = op

    def report(self, kind, message):
        self._op.report(kind, message)


class COVERBAL_OT_resynthesize(_LinkJob, bpy.types.Operator):
    """Rebuild the motion of the selected link from its (edited) gesture track in the sequencer, without
    running the speech model again"""
    bl_idname = "coverbal.resynthesize"
    bl_label = "Resynthesize"
    bl_options = {'REGISTER', 'UNDO'}

    link_index: IntProperty(name="Link", default=-1, description="Link to resynthesize (-1: the selected one)")

    def _run(self, context, link, modal):
        scene = context.scene
        prepared = _prepare_link(self, context, link)
        if prepared is None:
            return {'CANCELLED'}
        request, options, mode = prepared
        if not annotations.gesture_strips(scene, request.strip_name) and \
                bake.find_own_action("strip:" + request.strip_name, link.armature.name) is None:
            self.report({'ERROR'}, "Coverbal: strip '%s' has no gesture track yet; press Bake Gestures first"
                        % request.strip_name)
            return {'CANCELLED'}
        labels = annotations.read_gesture_track(scene, request.strip_name, request.timing.frame_final_start,
                                                request.timing.frame_count)
        # The timing comes from the speech: decode it as Bake Gestures does.
        if request.beat_timing and not _decode_request_audio(self, request):
            return {'CANCELLED'}
        obj = link.armature

        def work(progress):
            return pipeline.resynthesize_for_strip(request, labels, progress)

        def finish(ctx, motion):
            action, result = bake.bake_motion(obj, motion, request.timing.frame_final_start, request.strip_name,
                                              "strip:" + request.strip_name, mode, options)
            _report_warnings(self, result.warnings, result.notes)
            self.report({'INFO'}, "Coverbal: resynthesized '%s' on %s from its gesture track (%d of %d frames "
                        "gesture)" % (request.strip_name, obj.name, int(np.count_nonzero(labels)), len(labels)))
            return {'FINISHED'}

        return self.run_job(context, work, finish, "resynthesize", modal=modal)


_scheme_items = []


def _annotation_scheme_items():
    """The core's annotation schemes (the default first) for the Labels menu; Blender keeps only pointers to
    these strings, so the list is held here."""
    if not _scheme_items:
        ok, _ = native.available()
        schemes = native.load().annotation_schemes() if ok else [("NONE", "(native module unavailable)", "")]
        _scheme_items[:] = [(name, title, description) for name, title, description in schemes]
    return _scheme_items


class COVERBAL_OT_train_model(_ReportingJob, bpy.types.Operator):
    """Train a model from a folder of takes: BVH files, each with an audio file of the same name for the
    speech model (a BVH alone adds to the motion model). Runs in the background; Esc cancels"""
    bl_idname = "coverbal.train_model"
    bl_label = "Train Model"

    directory: StringProperty(name="Takes Folder", subtype='DIR_PATH')
    output: StringProperty(name="Model File", subtype='FILE_PATH',
                           description="Where to write the model (default: model.cvb in the takes folder)")
    latent_dim: IntProperty(name="Latent Dimensions", default=9, min=2, max=30,
                            description="GPDM latent dimensions (the paper uses 9)")
    iterations: IntProperty(name="Iterations", default=300, min=1, max=5000,
                            description="GPDM optimiser iterations")
    stop_early: BoolProperty(name="Stop Early", default=False,
                             description="Stop the motion model once its error on poses between the training "
                             "frames stops improving (Iterations stays the limit); usually much faster")
    use_for_link: BoolProperty(name="Use for Selected Link", default=True,
                               description="Make the selected strip link use the new model")
    annotation: EnumProperty(
        name="Labels", items=lambda self, context: _annotation_scheme_items(),
        description="How the training motion is labelled, i.e. what the speech model learns to predict")

    _interactive = False  # set when started from the UI: then training runs as a modal job

    def invoke(self, context, event):
        self._interactive = True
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
        latent_dim, iterations, annotation, stop_early = (self.latent_dim, self.iterations, self.annotation,
                                                          self.stop_early)
        scene = context.scene
        link_index = scene.coverbal.link_index if self.use_for_link else -1

        def work(progress):
            return training.train(takes, output, latent_dim, iterations, progress=progress, annotation=annotation,
                                  stop_early=stop_early)

        def finish(ctx, path):
            links = ctx.scene.coverbal.links
            if 0 <= link_index < len(links):
                links[link_index].model_path = path
            self.report({'INFO'}, "Coverbal: trained %s from %d takes" % (path, len(takes)))
            return {'FINISHED'}

        return self.run_job(context, work, finish, "train", modal=modal)


CLASSES = (COVERBAL_OT_auto_bone_map, COVERBAL_OT_apply_preset, COVERBAL_OT_bake_bvh, COVERBAL_OT_link_strip,
           COVERBAL_OT_unlink_strip, COVERBAL_OT_bake_gestures, COVERBAL_OT_bake_all,
           COVERBAL_OT_resynthesize, COVERBAL_OT_train_model)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)

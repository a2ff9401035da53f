# SPDX-License-Identifier: GPL-3.0-or-later
"""Live Gestures: speech spoken into the core's live session (core/live.py) and the selected link's armature posed in
the viewport as the poses come (a timer on the main thread applies the newest one). The speech is the link's sound
strip, played delayed by the session's send delay (its latency and a margin for compute) and one 10 ms chunk so that
speech and motion line up, or a microphone (Live Source; any sound input device), which runs until Esc. Esc stops.
With Record, what was seen is written as an action the way a bake writes one (the same retargeting, the same action,
stash and undo rules), from the strip's first frame, or for a microphone from the frame that was current.

From scripts and in --background (execute) the strip is fed as fast as the session computes and every pose is
applied in turn: the same steps as the modal run, without waiting for real time; a microphone is read for the given
seconds."""
import bpy
from bpy.props import BoolProperty, FloatProperty, IntProperty

from ..core import live, models, native, pipeline, timing
from . import bake, compat, linkbake, links
from .jobs import refuse_while_busy, report_internal_error
from .ops_common import USER_ERRORS, report_warnings
from .ops_links import link_at, link_poll

LIVE_ERRORS = USER_ERRORS + (live.LiveError,)


def _set_rotation(pose_bone, q):
    """Basis quaternion q (w, x, y, z) into the bone's own rotation mode."""
    from mathutils import Quaternion
    mode = pose_bone.rotation_mode
    if mode == 'QUATERNION':
        pose_bone.rotation_quaternion = q
    elif mode == 'AXIS_ANGLE':
        axis, angle = Quaternion(q).to_axis_angle()
        pose_bone.rotation_axis_angle = (angle, *axis)
    else:
        pose_bone.rotation_euler = Quaternion(q).to_euler(mode, pose_bone.rotation_euler)


class LiveRun:
    """One live run of a link: set up on the main thread, stepped by the caller, finished once."""

    def __init__(self, context, link, pace=True, seconds=0.0):
        scene = context.scene
        native.load()
        self.microphone = scene.coverbal.live_source == 'MICROPHONE'
        if self.microphone:
            if link.armature is None or link.armature.type != 'ARMATURE':
                raise bake.BakeError("link has no armature")
            model_path = models.resolve_model_path(bpy.path.abspath(link.model_path) if link.model_path else "")
            self.request = None
            self.first_frame = int(scene.frame_current)
        else:
            request = linkbake.strip_request(scene, link)
            linkbake.decode_request_audio(request)
            if request.samples is None or len(request.samples) == 0:
                raise pipeline.SourceError("strip '%s': no audio samples in its audible range" % request.strip_name)
            model_path = request.model_path
            self.request = request
            self.first_frame = request.timing.frame_final_start
        self.obj = link.armature
        self.uid = links.ensure_uid(link)
        self.fps = timing.scene_fps(scene.render.fps, scene.render.fps_base)
        model = models.load_model(model_path)
        if not model.has_speech_model:
            raise models.ModelError("model %s has no speech model (trained from motion only)" % model_path)
        self.poser = live.LivePoser(model, bake.target_skeleton(self.obj), bake.ensure_bone_map(self.obj),
                                    linkbake.scene_retarget_options(scene))
        if self.microphone:  # opened here: a missing device is refused before anything changes
            source = live.DeviceSource(scene.coverbal.live_device,
                                       rates=(model.features.analysis_rate, 48000.0, 44100.0), seconds=seconds)
            self.source_name = "microphone '%s'" % source.name
        else:
            source = live.SampleSource(self.request.samples, self.request.sample_rate, pace=pace)
            self.source_name = "'%s'" % self.request.strip_name
        self.stream = live.LiveStream(model, source, preset=scene.coverbal.live_preset, fps=self.fps,
                                      seed=int(link.seed), gesture_amount=float(link.gesture_amount))
        self.recorded = []
        self.applied = 0
        self.warnings = []
        self._source_said = 0  # the source's warnings already reported while it ran (new_source_warnings)
        # What the run changes and gives back: the rotations of the bones it poses, and the active action (cleared so
        # that the live pose shows; an action would override it on the next evaluation).
        ad = self.obj.animation_data
        self._action = ad.action if ad is not None else None
        self._slot = compat.action_slot(self.obj)
        self._saved = {}
        self._handle = None

    def start(self):
        if self._action is not None:
            compat.assign_action(self.obj, None)
        self.stream.start()

    def play_sound(self):
        """Plays the strip's audible speech, delayed by LiveStream.sound_delay_s (the latency, the core's margin for
        compute and one chunk; Blender's aud; nothing where there is none)."""
        if self.request is None:  # a microphone: the speaker is heard as they speak
            return
        try:
            import aud
        except ImportError:
            return
        try:
            rate = float(self.request.sample_rate)
            sound = aud.Sound.buffer(self.request.samples.reshape(-1, 1).astype("float32"), rate)
            self._handle = aud.Device().play(sound.delay(self.stream.sound_delay_s))
        except Exception as e:  # no sound device (a render node, a CI machine): the motion still runs
            self.warnings.append("the speech could not be played (%s); the character moves without it" % e)

    def step(self):
        """Applies the newest pose that arrived (keeping every one for Record); False once the stream has ended."""
        frames, poses, _ = self.stream.drain()
        if len(frames):
            self.recorded.append(poses)
            self.apply(poses[-1:])
        return not self.stream.finished

    def apply(self, poses):
        result = self.poser.pose(poses, self.fps)
        for m, name in enumerate(result.bone_names):
            pb = self.obj.pose.bones[name]
            if name not in self._saved:
                self._saved[name] = (pb.rotation_mode, tuple(pb.rotation_quaternion), tuple(pb.rotation_euler),
                                     tuple(pb.rotation_axis_angle))
            _set_rotation(pb, result.rotations[-1, m])
        self.applied += 1
        if not self.warnings:
            self.warnings = list(result.warnings)

    def new_source_warnings(self):
        """The source's warnings that came since the last call (a silent microphone is said while the run goes on);
        finish() reports only the others."""
        new = self.stream.source.warnings[self._source_said:]
        self._source_said += len(new)
        return new

    def run_to_end(self):
        """Feeds the strip as fast as the session computes, applying every pose in turn (execute)."""
        while True:
            self.stream.wait()
            frames, poses, _ = self.stream.drain()
            for k in range(len(frames)):
                self.apply(poses[k:k + 1])
            if len(frames):
                self.recorded.append(poses)
            if self.stream.finished:
                return

    def finish(self, record):
        """Stops the stream, gives the rig its pose and action back, and with `record` bakes what was seen (returns
        the action, or None)."""
        self.stream.stop()
        if self._handle is not None:
            self._handle.stop()
            self._handle = None
        for name, (mode, q, e, aa) in self._saved.items():
            pb = self.obj.pose.bones.get(name)
            if pb is not None:
                pb.rotation_quaternion, pb.rotation_euler, pb.rotation_axis_angle = q, e, aa
        self._saved = {}
        if self._action is not None:
            compat.assign_action(self.obj, self._action, self._slot)
            self._action = None
        unsaid = self.stream.source.warnings[self._source_said:]
        self.warnings += unsaid
        if not record or not self.recorded:
            return None
        import numpy as np
        motion = self.poser.motion(np.concatenate(self.recorded), self.fps)
        # A new recording of the same source on the same link replaces the last (as a bake does; undo brings it
        # back); the strip's and the microphone's are two sources.
        source, key = ("Microphone", "live:microphone:") if self.request is None else (self.request.strip_name, "live:")
        action, result = bake.bake_motion(self.obj, motion, self.first_frame,
                                          links.action_name(self.obj, source) + " (live)", key + self.uid,
                                          bpy.context.scene.coverbal.bake_mode, self.poser.options)
        self.warnings = list(result.warnings) + list(result.notes) + unsaid
        return action


class COVERBAL_OT_live_gestures(bpy.types.Operator):
    """Speak the linked sound strip, or into a microphone (Live Source), to the gesture model live: the armature
    moves in the viewport as the speech goes (Esc stops); with Record, what was seen becomes an action"""
    bl_idname = "coverbal.live_gestures"
    bl_label = "Live Gestures"
    bl_options = {'REGISTER', 'UNDO'}

    link_index: IntProperty(name="Link", default=-1, options={'HIDDEN', 'SKIP_SAVE'},
                            description="Link to run (-1: the selected one)")
    record: BoolProperty(name="Record", default=False, options={'SKIP_SAVE'},
                         description="Write what was seen as an action, as a bake would (undo removes it)")
    seconds: FloatProperty(name="Seconds", default=0.0, min=0.0, options={'SKIP_SAVE'},
                           description="With a microphone as the live source: stop after so many seconds of speech "
                                       "(0: run until Esc; a script must give it)")

    _run = None
    _timer = None

    @classmethod
    def poll(cls, context):
        if refuse_while_busy(cls):
            return False
        return link_poll(cls, context, need_active=True)

    def _prepare(self, context, pace):
        link = link_at(context, self.link_index)
        if link is None:
            self.report({'ERROR'}, "Coverbal: select a speech link")
            return None
        if not pace and context.scene.coverbal.live_source == 'MICROPHONE' and self.seconds <= 0:
            self.report({'ERROR'}, "Coverbal: Live Gestures from a microphone in a script needs seconds > 0 (it would "
                                   "run until Esc)")
            return None
        try:
            return LiveRun(context, link, pace=pace, seconds=self.seconds)
        except LIVE_ERRORS as e:
            self.report({'ERROR'}, "Coverbal: %s" % e)
            return None

    def execute(self, context):
        run = self._prepare(context, pace=False)
        if run is None:
            return {'CANCELLED'}
        try:
            run.start()
            run.run_to_end()
        except Exception as e:  # the rig gets its action and pose back whatever went wrong
            return self._abort(run, e)
        return self._finish(context, run)

    def _abort(self, run, error):
        try:
            run.finish(record=False)
        except Exception:  # already failing: the first error is the one to report
            pass
        if isinstance(error, LIVE_ERRORS):
            self.report({'ERROR'}, "Coverbal: %s" % error)
            return {'CANCELLED'}
        return report_internal_error(self, error, "running Live Gestures")

    def invoke(self, context, event):
        self.record = context.scene.coverbal.live_record
        run = self._prepare(context, pace=True)
        if run is None:
            return {'CANCELLED'}
        run.start()
        run.play_sound()
        self._run = run
        wm = context.window_manager
        self._timer = wm.event_timer_add(1.0 / run.fps, window=context.window)
        wm.modal_handler_add(self)
        self.report({'INFO'}, "Coverbal: live from %s (%.2f s behind the speech; Esc stops)"
                    % (run.source_name, run.stream.sound_delay_s))
        return {'RUNNING_MODAL'}

    def modal(self, context, event):
        run = self._run
        if event.type in {'ESC', 'RIGHTMOUSE'} and event.value == 'PRESS':
            return self._end(context)
        if event.type != 'TIMER':
            return {'PASS_THROUGH'}
        try:
            going = run.step()
        except Exception as e:  # stop cleanly: timer, thread, sound, and the rig's action and pose given back
            context.window_manager.event_timer_remove(self._timer)
            self._run = None
            return self._abort(run, e)
        for w in run.new_source_warnings():
            self.report({'WARNING'}, "Coverbal: %s" % w)
        for area in context.screen.areas if context.screen else ():
            if area.type == 'VIEW_3D':
                area.tag_redraw()
        return {'RUNNING_MODAL'} if going else self._end(context)

    def _end(self, context):
        context.window_manager.event_timer_remove(self._timer)
        run, self._run = self._run, None
        return self._finish(context, run)

    def _finish(self, context, run):
        try:
            action = run.finish(record=self.record)
        except Exception as e:
            return self._abort(run, e)
        report_warnings(self, run.warnings)
        if action is not None:
            self.report({'INFO'}, "Coverbal: recorded %d live frames onto %s as action '%s'"
                        % (sum(len(p) for p in run.recorded), run.obj.name, action.name))
        else:
            self.report({'INFO'}, "Coverbal: live run ended (%d poses shown)" % run.applied)
        return {'FINISHED'}

# SPDX-License-Identifier: GPL-3.0-or-later
"""Faults during Bake Gestures leave the artist's work as it was: a sound file missing or moved, a muted strip
or channel, a sound without samples, a corrupt or truncated model, a model whose skeleton lacks the joints the
bone map needs, cancel in the middle of a bake, an exception inside the worker, and a failure while the action
is being written (on a first bake, a re-bake and an NLA re-bake).

For each: the operator cancels and reports what happened (naming the file, strip or joints), no action is
added, the artist's hand-keyed action (assigned before the bake) keeps every key and handle, the armature's
active action, NLA tracks and the sequencer's strips are unchanged, and the undo history has no new step.
No traceback may reach the console (blender_tests/run.py fails on one): internal errors are reported in one
line naming the log file that holds the traceback.
"""
import contextlib
import os
import shutil
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blender_test_support as support  # noqa: E402
import test_addon_bake as kit  # noqa: E402  (the generated armature, WAV and take)

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import coverbal  # noqa: E402
from coverbal.blender import bake, compat, jobs, rigify  # noqa: E402
from coverbal.core import models, pipeline, retarget  # noqa: E402


def setUpModule():
    coverbal.register()


def tearDownModule():
    coverbal.unregister()


def artist_action(obj):
    """The artist's own hand-keyed action, assigned before any bake: Bezier keys on two bones with moved
    handles, so any rewrite of it would show."""
    action = bpy.data.actions.new("ArtistWave")
    compat.assign_action(obj, action)
    for bone, index, keys in (("LeftForeArm", 1, [(1, 0.9), (12, 0.6), (30, 1.0)]),
                              ("RightArm", 2, [(3, -0.2), (25, 0.35)])):
        path = 'pose.bones["%s"].rotation_quaternion' % bone
        fc = compat.new_fcurve(action, obj, path, index, bone)
        for frame, value in keys:
            fc.keyframe_points.insert(frame, value)
        k = fc.keyframe_points[0]
        k.handle_left_type = k.handle_right_type = 'FREE'
        k.handle_right = (k.co[0] + 2.0, k.co[1] + 0.3)
    return action


def fcurve_state(action):
    out = []
    for fc in compat.action_fcurves(action):
        keys = [(tuple(k.co), tuple(k.handle_left), tuple(k.handle_right), k.interpolation, k.handle_left_type,
                 k.handle_right_type) for k in fc.keyframe_points]
        out.append((fc.data_path, fc.array_index, fc.group.name if fc.group else "", fc.extrapolation, keys))
    return sorted(out)


def work_state(scene):
    """Everything a failed bake must leave as it was."""
    objects = {}
    for obj in scene.objects:
        ad = obj.animation_data
        objects[obj.name] = None if ad is None else (
            ad.action.name if ad.action else None,
            [(t.name, t.mute, [(s.name, s.action.name if s.action else None, s.frame_start, s.frame_end, s.mute)
                               for s in t.strips]) for t in ad.nla_tracks])
    return {
        "actions": sorted((a.name, a.use_fake_user, a.get(bake.ACTION_SOURCE_KEY), fcurve_state(a))
                          for a in bpy.data.actions),
        "objects": objects,
        "strips": sorted((s.name, s.type, s.channel, s.frame_final_start, s.frame_final_end, s.mute)
                         for s in compat.strips_all(scene)),
        "frames": (scene.frame_current, scene.frame_start, scene.frame_end),
    }


@contextlib.contextmanager
def replaced(owner, name, value):
    saved = getattr(owner, name)
    setattr(owner, name, value)
    try:
        yield saved
    finally:
        setattr(owner, name, saved)


@contextlib.contextmanager
def console_output():
    """Captures what Blender prints on stdout (its report lines too: '<Type>: <message>') into a list of one
    string, filled when the block ends."""
    captured = []
    sys.stdout.flush()
    saved = os.dup(1)
    with tempfile.TemporaryFile(mode="w+") as fh:
        os.dup2(fh.fileno(), 1)
        try:
            yield captured
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)
            fh.seek(0)
            captured.append(fh.read())
    sys.stdout.write(captured[0])


class FaultTestCase(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="coverbal_faults_")
        cls.wav = os.path.join(cls.tmp, "speech.wav")
        kit.write_wav(cls.wav, seconds=2.0)
        cls.bvh = os.path.join(cls.tmp, "take.bvh")
        kit.write_bvh(cls.bvh)

    def stand_in(self, request, progress=None):
        """A generator for faults that are not about the speech model: the generated take (through the native
        reader and resampler, with progress and cancel), cut to the strip, with a gesture track."""
        motion = pipeline.source_motion_from_bvh(self.bvh, fps=request.timing.fps, progress=progress)
        n = min(motion.frames, request.timing.frame_count)
        labels = ((np.arange(n) // 10) % 2).astype(np.int8)
        return retarget.SourceMotion(motion.skeleton, motion.fps, motion.world_rotations[:n],
                                     motion.root_positions[:n], labels, ["rest", "gesture"])

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def setUp(self):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        self.scene = bpy.context.scene
        self.scene.render.fps, self.scene.render.fps_base = 30, 1.0
        self.obj = kit.training_armature()
        self.mine = artist_action(self.obj)

    def link(self, path=None, name="Speech", frame_start=1):
        strip = support.new_sound_strip(self.scene, name, path or self.wav, 1, frame_start)
        bpy.context.view_layer.objects.active = self.obj
        self.assertEqual(bpy.ops.coverbal.link_strip(strip=strip.name), {'FINISHED'})
        return strip, self.scene.coverbal.links[self.scene.coverbal.link_index]

    def copy_of(self, path, name):
        out = os.path.join(self.tmp, name)
        shutil.copy(path, out)
        return out

    def assertFaultLeavesWork(self, expected, *more, op=None):
        """Runs Bake Gestures (as a click does: with its undo step) expecting an ERROR report containing every
        string given; checks the work and the undo history are unchanged. Returns the report."""
        op = op or bpy.ops.coverbal.bake_gestures
        before = work_state(self.scene)
        bpy.ops.ed.undo_push(message="before the move")
        self.obj.location.x = 0.5
        bpy.ops.ed.undo_push(message="artist moved the character")
        moved = work_state(self.scene)
        with self.assertRaises(RuntimeError) as ctx:
            op('EXEC_DEFAULT', True)
        message = str(ctx.exception)
        for text in (expected,) + more:
            self.assertIn(text, message)
        self.assertNotIn("Traceback", message)
        self.assertEqual(work_state(self.scene), moved)  # the active action is compared by name in there
        # The fault pushed no undo step: one undo goes back past the artist's move, not to it.
        bpy.ops.ed.undo()
        self.scene = bpy.context.scene  # Python references die with an undo: look everything up again
        self.obj = bpy.data.objects["Speaker"]
        self.mine = bpy.data.actions["ArtistWave"]
        self.assertEqual(self.obj.location.x, 0.0)
        self.assertEqual(work_state(self.scene), before)
        return message


class SoundFaults(FaultTestCase):
    def test_sound_file_missing(self):
        gone = self.copy_of(self.wav, "gone.wav")
        self.link(gone)
        os.remove(gone)
        self.assertFaultLeavesWork("not found", gone)

    def test_sound_file_moved(self):
        old = self.copy_of(self.wav, "take1.wav")
        self.link(old)
        os.makedirs(os.path.join(self.tmp, "moved"), exist_ok=True)
        shutil.move(old, os.path.join(self.tmp, "moved", "take1.wav"))
        self.assertFaultLeavesWork("not found", old)

    def test_muted_strip(self):
        strip, _ = self.link()
        strip.mute = True
        self.assertFaultLeavesWork("'Speech' is muted", "unmute")

    def test_muted_channel(self):
        strip, _ = self.link()
        channels = getattr(self.scene.sequence_editor, "channels", None)
        if channels is None:
            self.skipTest("this Blender has no sequencer channel settings")
        channels[strip.channel].mute = True
        self.assertFaultLeavesWork("'Speech' is muted", "channel %d is muted" % strip.channel)

    def test_sound_without_samples(self):
        empty = self.copy_of(self.wav, "empty.wav")
        self.link(empty)  # the strip keeps its length; the file is then replaced by one holding no samples
        kit.write_wav(empty, seconds=0.0)
        self.assertFaultLeavesWork("no samples", "empty.wav")

    def test_strip_of_a_sound_without_samples(self):
        empty = os.path.join(self.tmp, "silence0.wav")
        kit.write_wav(empty, seconds=0.0)
        try:
            strip = support.new_sound_strip(self.scene, "Nothing", empty, 1, 1)
        except RuntimeError as e:  # Blender itself refuses such a strip: nothing to bake then
            self.assertIn("silence0.wav", str(e))
            return
        bpy.context.view_layer.objects.active = self.obj
        self.assertEqual(bpy.ops.coverbal.link_strip(strip=strip.name), {'FINISHED'})
        self.assertFaultLeavesWork("silence0.wav")


    def test_truncated_sound_file_bakes_with_a_warning(self):
        """A WAV whose data stops before its header says (a copy cut off): Blender's decoder reads what is there
        without a word, so the bake goes on, and the report warns naming the file and how much was read."""
        cut = os.path.join(self.tmp, "cut_short.wav")
        whole = open(self.wav, "rb").read()
        with open(cut, "wb") as fh:
            fh.write(whole[:44 + (len(whole) - 44) // 2])  # the 44-byte header still declares 2 s
        self.link(cut)
        with console_output() as out:
            self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        warning = [line for line in out[0].splitlines() if "shorter than the file's header says" in line]
        self.assertTrue(warning, out[0])
        self.assertIn("cut_short.wav", warning[0])
        self.assertIn("50 %", warning[0])
        self.assertEqual(fcurve_state(self.mine), fcurve_state(bpy.data.actions["ArtistWave"]))

    def test_whole_sound_file_bakes_without_an_audio_warning(self):
        self.link()
        with console_output() as out:
            self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        self.assertNotIn("header says", out[0])


class ModelFaults(FaultTestCase):
    def setUp(self):
        super().setUp()
        self.strip, self.link_ = self.link()
        models._loaded.clear()

    def model_copy(self, name, edit):
        data = bytearray(open(models.demo_model_path(), "rb").read())
        data = edit(data)
        path = os.path.join(self.tmp, name)
        with open(path, "wb") as fh:
            fh.write(bytes(data))
        return path

    def test_truncated_model(self):
        self.link_.model_path = self.model_copy("truncated.cvb", lambda d: d[:len(d) // 2])
        self.assertFaultLeavesWork("truncated.cvb")

    def test_model_cut_inside_its_header(self):
        self.link_.model_path = self.model_copy("header_cut.cvb", lambda d: d[:200])
        self.assertFaultLeavesWork("header_cut.cvb")

    def test_corrupt_model_header(self):
        def corrupt(d):
            d[8:72] = b"\xff\xfe{not json" + bytes(range(54))
            return d
        self.link_.model_path = self.model_copy("corrupt.cvb", corrupt)
        self.assertFaultLeavesWork("corrupt.cvb")

    def test_corrupt_model_data(self):
        """Garbage in the tensors (the header intact): refused naming the file, or baked with finite keys only,
        never NaN keys in an action."""
        def corrupt(d):
            rng = np.random.default_rng(3)
            start = len(d) // 3
            d[start:start + 4096] = rng.integers(0, 256, 4096, dtype=np.uint8).tobytes()
            return d
        self.link_.model_path = self.model_copy("garbled.cvb", corrupt)
        try:
            result = bpy.ops.coverbal.bake_gestures()
        except RuntimeError as e:
            self.assertIn("garbled.cvb", str(e))
            self.assertEqual(self.obj.animation_data.action, self.mine)
            return
        self.assertEqual(result, {'FINISHED'})
        for fc in compat.action_fcurves(self.obj.animation_data.action):
            co = np.empty(2 * len(fc.keyframe_points), dtype=np.float32)
            fc.keyframe_points.foreach_get("co", co)
            self.assertTrue(np.all(np.isfinite(co)), fc.data_path)

    def renamed_joints(self, which):
        """A stand-in generator: motion on a skeleton whose joints in `which` (all if None) carry other names,
        as from a model trained on another skeleton."""
        def generate(request, progress=None):
            motion = self.stand_in(request, progress)
            names = ["Model_" + n if which is None or n in which else n for n in motion.skeleton.names]
            motion.skeleton = retarget.SourceSkeleton(names, motion.skeleton.parents,
                                                      motion.skeleton.rest_positions, motion.skeleton.rest_rotations)
            return motion
        return generate

    def test_model_skeleton_lacks_every_mapped_joint(self):
        with replaced(pipeline, "generate_for_strip", self.renamed_joints(None)):
            self.assertFaultLeavesWork("no bone of the bone map matches", "'Hips' is not in the motion")

    def test_model_skeleton_lacks_some_mapped_joints(self):
        """Joints the model lacks are named in warnings; the rest is baked (the artist's action is stashed)."""
        with replaced(pipeline, "generate_for_strip", self.renamed_joints({"LeftHand", "RightHand"})):
            with console_output() as out:
                self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        self.assertIn("source joint 'LeftHand' is not in the motion", out[0])
        self.assertIn("source joint 'RightHand' is not in the motion", out[0])
        paths = {fc.data_path for fc in compat.action_fcurves(self.obj.animation_data.action)}
        self.assertFalse([p for p in paths if "Hand" in p])
        self.assertTrue([p for p in paths if "ForeArm" in p])
        self.assertEqual(fcurve_state(self.mine), fcurve_state(bpy.data.actions["ArtistWave"]))


class JobFaults(FaultTestCase):
    def setUp(self):
        super().setUp()
        self.strip, self.link_ = self.link()

    def test_cancel_in_the_middle(self):
        """Esc half-way through generation by the demo model (job.cancel() while the native pipeline runs):
        cancelled, reported, nothing written."""
        self.check_cancel(pipeline.generate_for_strip, 0.5)

    def test_cancel_while_reading(self):
        """The same, in the stand-in's native reading and resampling steps."""
        self.check_cancel(self.stand_in, 0.3)

    def check_cancel(self, real, at):
        started, seen = [], []

        class RecordedJob(jobs.Job):
            def __init__(self, *args, **kw):
                super().__init__(*args, **kw)
                started.append(self)

        def generate(request, progress=None):
            def pressing_esc(fraction, stage=""):
                seen.append(fraction)
                if fraction >= at and not started[-1]._cancel.is_set():
                    started[-1].cancel()  # what the modal operator does on Esc
                return progress(fraction, stage)
            return real(request, pressing_esc)

        before = work_state(self.scene)
        with replaced(jobs, "Job", RecordedJob), replaced(pipeline, "generate_for_strip", generate):
            with console_output() as out:
                result = bpy.ops.coverbal.bake_gestures('EXEC_DEFAULT', True)
        self.assertEqual(result, {'CANCELLED'})
        self.assertTrue(started[-1].cancelled)
        self.assertTrue([f for f in seen if at <= f < 0.95], "cancelled before the middle: %s" % seen)
        self.assertEqual(len([f for f in seen if f >= at]), 1, "work went on after the cancel: %s" % seen)
        self.assertIn("Coverbal: cancelled", out[0])
        self.assertEqual(work_state(self.scene), before)

    def test_exception_inside_the_worker(self):
        def generate(request, progress=None):
            progress(0.3, "extracting features")
            raise RuntimeError("boom in the worker")

        log = jobs.error_log_path()
        size = os.path.getsize(log) if os.path.exists(log) else 0
        with replaced(pipeline, "generate_for_strip", generate):
            message = self.assertFaultLeavesWork("internal error", "RuntimeError: boom in the worker", log)
        self.assertIn("Bake Gestures", message)
        with open(log) as fh:
            fh.seek(size)
            details = fh.read()
        self.assertIn("Traceback", details)
        self.assertIn("boom in the worker", details)

    def test_exception_in_bake_all(self):
        def generate(request, progress=None):
            raise KeyError("missing table")

        with replaced(pipeline, "generate_for_strip", generate):
            self.assertFaultLeavesWork("internal error", "KeyError", op=bpy.ops.coverbal.bake_all)


class WriteFaults(FaultTestCase):
    """The action is written all or nothing: a failure after some F-curves exist puts everything back."""

    def setUp(self):
        super().setUp()
        self.strip, self.link_ = self.link()
        self.calls = 0
        self.generator = replaced(pipeline, "generate_for_strip", self.stand_in)
        self.generator.__enter__()
        self.addCleanup(self.generator.__exit__, None, None, None)

    def failing_refine(self, error):
        def refine(obj, result, frames, curves, location_curves):
            self.calls += 1
            self.assertTrue(any(len(fc.keyframe_points) for cs in curves.values() for fc in cs))  # half-written
            raise error
        return refine

    def bvh_sway(self):
        self.bvh = os.path.join(self.tmp, "sway.bvh")
        kit.write_bvh(self.bvh, hips_sway_cm=10.0)
        self.scene.coverbal.root_motion = True

    def test_failure_while_writing_the_first_bake(self):
        with replaced(rigify, "refine_constrained_bones", self.failing_refine(MemoryError("out of memory"))):
            self.assertFaultLeavesWork("internal error", "MemoryError")
        self.assertEqual(self.calls, 1)
        self.assertEqual(len(self.obj.animation_data.nla_tracks), 0)  # the artist's action was not stashed
        self.assertFalse(self.mine.use_fake_user)

    def test_non_finite_motion_is_refused(self):
        def poison(obj, result, frames, curves, location_curves):
            self.calls += 1
            result.rotations[5, 2] = np.nan
        with replaced(rigify, "refine_constrained_bones", poison):
            self.assertFaultLeavesWork("non-finite", "nothing was written")
        self.assertEqual(self.calls, 1)

    def test_failure_while_rewriting_an_earlier_bake(self):
        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        ours = self.obj.animation_data.action
        self.assertNotEqual(ours, self.mine)
        keys = fcurve_state(ours)
        self.assertTrue(keys)
        self.bvh_sway()  # a different motion would be written
        with replaced(rigify, "refine_constrained_bones", self.failing_refine(RuntimeError("disk full"))):
            self.assertFaultLeavesWork("internal error", "disk full")
        ours = self.obj.animation_data.action
        self.assertEqual(fcurve_state(ours), keys)
        self.assertTrue(ours.get(bake.ACTION_SOURCE_KEY))
        self.assertEqual([a.name for a in bpy.data.actions if a.get(bake.ACTION_SOURCE_KEY)], [ours.name])
        # And the next bake still finds and replaces it.
        count = len(bpy.data.actions)
        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        self.assertEqual(len(bpy.data.actions), count)
        self.assertNotEqual(fcurve_state(self.obj.animation_data.action), keys)

    def test_failure_while_rewriting_an_nla_bake(self):
        self.scene.coverbal.bake_mode = 'NLA'
        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        track = self.obj.animation_data.nla_tracks[bake.NLA_TRACK_NAME]
        self.assertEqual(len(track.strips), 1)
        track.strips[0].influence = 0.75  # the artist's setting on our strip
        track.strips[0].use_animated_influence = False
        self.bvh_sway()
        with replaced(rigify, "refine_constrained_bones", self.failing_refine(RuntimeError("evaluation failed"))):
            self.assertFaultLeavesWork("internal error", "evaluation failed")
        track = self.obj.animation_data.nla_tracks[bake.NLA_TRACK_NAME]
        self.assertEqual(len(track.strips), 1)
        self.assertAlmostEqual(track.strips[0].influence, 0.75)
        self.assertTrue(track.strips[0].action.get(bake.ACTION_SOURCE_KEY))


if __name__ == "__main__":
    support.run([SoundFaults, ModelFaults, JobFaults, WriteFaults])

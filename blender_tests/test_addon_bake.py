# SPDX-License-Identifier: GPL-3.0-or-later
"""The add-on's operators in --background: non-destructive baking, re-bake, undo, frame rates, strip links
and error reports.

Self-contained: a BVH take on the training skeleton (made-up offsets, one analytically known joint
motion) and WAV files are generated in a temporary folder, so no shared data is needed. Errors must come
back as operator reports (bpy.ops raises RuntimeError carrying the report text) and never as a Python
traceback inside the operator (blender_tests/run.py also fails on any "Traceback" in the output).
"""
import math
import os
import shutil
import struct
import sys
import tempfile
import unittest
import wave

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import armatures  # noqa: E402
import blender_test_support as support  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import coverbal  # noqa: E402
from coverbal.blender import compat  # noqa: E402
from coverbal.core import bonemap, retarget  # noqa: E402

BVH_FPS = 60.0
BVH_SECONDS = 2.0
AMPLITUDE_DEG = 40.0   # RightForeArm Zrotation(t) = AMPLITUDE_DEG * sin(2 pi FREQ t); every other channel 0
FREQ = 0.5
OFFSETS = {  # made-up training-skeleton proportions (cm, Y up), bones along +Y
    "Hips": (0, 0, 0), "Spine": (0, 0, 0), "Spine2": (0, 30, 1), "Spine3": (0, 12, 0),
    "RightShoulder": (0, 0, 0), "RightArm": (-13, 11, 2), "RightForeArm": (0, 29, 0), "RightHand": (0, 23, 0),
    "LeftShoulder": (0, 0, 0), "LeftArm": (13, 11, 2), "LeftForeArm": (0, 29, 0), "LeftHand": (0, 24, 0),
}
PARENTS = {"Spine": "Hips", "Spine2": "Spine", "Spine3": "Spine2", "RightShoulder": "Spine3",
           "RightArm": "RightShoulder", "RightForeArm": "RightArm", "RightHand": "RightForeArm",
           "LeftShoulder": "Spine3", "LeftArm": "LeftShoulder", "LeftForeArm": "LeftArm", "LeftHand": "LeftForeArm"}


def write_bvh(path, hips_sway_cm=0.0):
    """The take: RightForeArm swings about Z; with hips_sway_cm the hips also sway along X (same sine)."""
    lines, order = ["HIERARCHY"], []

    def joint(name, depth):
        pad = "  " * depth
        lines.append(pad + ("ROOT " if name == "Hips" else "JOINT ") + name)
        lines.append(pad + "{")
        lines.append(pad + "  OFFSET %g %g %g" % OFFSETS[name])
        if name == "Hips":
            lines.append(pad + "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation")
        else:
            lines.append(pad + "  CHANNELS 3 Zrotation Yrotation Xrotation")
        order.append(name)
        kids = [k for k, p in PARENTS.items() if p == name]
        for k in kids:
            joint(k, depth + 1)
        if not kids:
            lines.extend([pad + "  End Site", pad + "  {", pad + "    OFFSET 0 9 0", pad + "  }"])
        lines.append(pad + "}")

    joint("Hips", 0)
    frames = int(BVH_SECONDS * BVH_FPS) + 1
    lines += ["MOTION", "Frames: %d" % frames, "Frame Time: %.10f" % (1.0 / BVH_FPS)]
    for f in range(frames):
        values = []
        for name in order:
            if name == "Hips":
                values += [hips_sway_cm * math.sin(2 * math.pi * FREQ * f / BVH_FPS), 95.0, 0.0, 0.0, 0.0, 0.0]
            elif name == "RightForeArm":
                values += [AMPLITUDE_DEG * math.sin(2 * math.pi * FREQ * f / BVH_FPS), 0.0, 0.0]
            else:
                values += [0.0, 0.0, 0.0]
        lines.append(" ".join("%.6f" % v for v in values))
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


def write_wav(path, seconds=3.0, rate=16000):
    with wave.open(path, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        n = int(seconds * rate)
        w.writeframes(b"".join(struct.pack("<h", int(8000 * math.sin(2 * math.pi * 220 * i / rate)))
                               for i in range(n)))


def training_armature(name="Speaker"):
    """Armature with the training skeleton's names and the BVH's rest pose (bones along the offsets)."""
    names = list(OFFSETS)
    parents = [names.index(PARENTS[n]) if n in PARENTS else -1 for n in names]
    rest = retarget.source_skeleton_from_bvh(names, parents, np.array([OFFSETS[n] for n in names], float))
    return armatures.from_bones(name, armatures.skeleton_bones(names, parents, rest.rest_positions))


def user_action(obj, name="UserAnim"):
    """An action of the artist's: one key on the left forearm."""
    action = bpy.data.actions.new(name)
    compat.assign_action(obj, action)
    fc = compat.new_fcurve(action, obj, 'pose.bones["LeftForeArm"].location', 0, "LeftForeArm")
    fc.keyframe_points.insert(5, 0.25)
    return action


def setUpModule():
    coverbal.register()


def tearDownModule():
    coverbal.unregister()


class BakeTestCase(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="coverbal_test_")
        cls.bvh = os.path.join(cls.tmp, "take.bvh")
        write_bvh(cls.bvh)
        cls.wav = os.path.join(cls.tmp, "speech.wav")
        write_wav(cls.wav)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def setUp(self):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        self.scene = bpy.context.scene
        self.scene.render.fps, self.scene.render.fps_base = 30, 1.0

    def bake(self, obj, **kw):
        bpy.context.view_layer.objects.active = obj
        return bpy.ops.coverbal.bake_bvh(filepath=self.bvh, **kw)

    def assertReports(self, substring, op, **kw):
        """The operator reports an error containing substring (bpy.ops turns ERROR reports into RuntimeError)."""
        with self.assertRaises(RuntimeError) as ctx:
            op(**kw)
        message = str(ctx.exception)
        self.assertIn(substring, message)
        self.assertNotIn("Traceback", message)
        return message


class NonDestructive(BakeTestCase):
    def test_rebake_replaces_only_our_action(self):
        obj = training_armature()
        mine = user_action(obj)
        same_name = bpy.data.actions.new("take")  # the artist's, unrelated, with our action's name
        same_name.use_fake_user = True
        self.assertEqual(self.bake(obj), {'FINISHED'})
        ours = obj.animation_data.action
        self.assertNotEqual(ours, mine)
        self.assertNotEqual(ours, same_name)
        self.assertEqual(ours.name, "take.001")
        self.assertEqual(len(compat.action_fcurves(same_name)), 0)
        # The artist's active action: kept, fake user, stashed on a muted NLA track, keys unchanged.
        self.assertTrue(mine.use_fake_user)
        stash = [t for t in obj.animation_data.nla_tracks if any(s.action == mine for s in t.strips)]
        self.assertEqual(len(stash), 1)
        self.assertTrue(stash[0].mute)
        self.assertEqual([tuple(k.co) for k in compat.action_fcurves(mine)[0].keyframe_points], [(5.0, 0.25)])
        count = len(bpy.data.actions)
        keys = len(compat.action_fcurves(ours)[0].keyframe_points)
        self.assertEqual(self.bake(obj), {'FINISHED'})
        self.assertEqual(len(bpy.data.actions), count)
        self.assertEqual(obj.animation_data.action, ours)
        self.assertEqual(len(compat.action_fcurves(ours)[0].keyframe_points), keys)  # replaced, not appended
        self.assertEqual(len(obj.animation_data.nla_tracks), 1)  # not stashed twice
        self.assertEqual(len(compat.action_fcurves(mine)), 1)

    def test_nla_mode_leaves_active_action(self):
        obj = training_armature()
        mine = user_action(obj)
        for _ in range(2):
            self.assertEqual(self.bake(obj, mode='NLA', frame_start=20), {'FINISHED'})
        self.assertEqual(obj.animation_data.action, mine)
        track = obj.animation_data.nla_tracks["Coverbal"]
        self.assertEqual(len(track.strips), 1)
        self.assertEqual(track.strips[0].frame_start, 20)
        self.assertTrue(track.strips[0].action.get("coverbal_source", "").startswith("bvh:"))

    def test_two_armatures_get_separate_actions(self):
        a, b = training_armature("A"), training_armature("B")
        self.assertEqual(self.bake(a), {'FINISHED'})
        self.assertEqual(self.bake(b), {'FINISHED'})
        self.assertNotEqual(a.animation_data.action, b.animation_data.action)

    def test_undo_restores_previous_state(self):
        # Blender 3.4 --background: operators called from Python push no undo step by default, so ed.undo
        # would have nothing to return to. What works: ed.undo_push for the state before, then call the
        # operator with the positional undo flag, op('EXEC_DEFAULT', True, ...), which pushes the bake's own
        # step (as a click in the UI does via bl_options UNDO), then ed.undo. Python references to ID data
        # are invalid after an undo: look everything up again by name.
        obj = training_armature()
        user_action(obj)
        bpy.ops.ed.undo_push(message="before bake")
        bpy.context.view_layer.objects.active = obj
        self.assertEqual(bpy.ops.coverbal.bake_bvh('EXEC_DEFAULT', True, filepath=self.bvh), {'FINISHED'})
        self.assertIn("take", bpy.data.actions)
        bpy.ops.ed.undo()
        obj = bpy.data.objects["Speaker"]
        self.assertNotIn("take", bpy.data.actions)
        self.assertEqual(obj.animation_data.action.name, "UserAnim")
        self.assertEqual(len(obj.animation_data.nla_tracks), 0)


class Timing(BakeTestCase):
    def check_rate(self, fps, fps_base):
        self.scene.render.fps, self.scene.render.fps_base = fps, fps_base
        rate = fps / fps_base
        obj = training_armature()
        self.assertEqual(self.bake(obj, frame_start=11), {'FINISHED'})
        frames = int(math.floor(BVH_SECONDS * rate + 1e-4)) + 1
        self.assertEqual(tuple(obj.animation_data.action.frame_range), (11.0, 10.0 + frames))
        worst = 0.0
        pb = obj.pose.bones["RightForeArm"]
        for k in range(0, frames, 3):
            self.scene.frame_set(11 + k)
            angle = math.degrees(pb.rotation_quaternion.angle)
            expected = abs(AMPLITUDE_DEG * math.sin(2 * math.pi * FREQ * k / rate))
            worst = max(worst, abs(angle - expected))
        # Scene frame 11 + k shows the take at k / rate seconds (slerp between 60 fps samples: < 0.05 deg).
        self.assertLess(worst, 0.05, "fps %g" % rate)
        # Frame 11 + k - 1 would be a whole frame off: the sine moves faster than this tolerance.
        self.assertGreater(AMPLITUDE_DEG * 2 * math.pi * FREQ / rate, 0.5)

    def test_23_976(self):
        self.check_rate(24, 1.001)

    def test_30(self):
        self.check_rate(30, 1.0)

    def test_default_start_is_scene_start(self):
        self.scene.frame_start = 7
        obj = training_armature()
        self.assertEqual(self.bake(obj), {'FINISHED'})
        self.assertEqual(obj.animation_data.action.frame_range[0], 7.0)


class RootMotion(BakeTestCase):
    def test_in_place_by_default_and_scaled_translation_on_request(self):
        sway = os.path.join(self.tmp, "sway.bvh")
        write_bvh(sway, hips_sway_cm=10.0)
        obj = training_armature()
        obj.location.z = 0.95 * 0.5  # hips at half the speaker's height: steps are halved
        obj.scale = (0.5, 0.5, 0.5)
        bpy.context.view_layer.objects.active = obj
        frames = int(BVH_SECONDS * 30) + 1
        for root_motion in (False, True):
            self.assertEqual(bpy.ops.coverbal.bake_bvh(filepath=sway, frame_start=1, root_motion=root_motion),
                             {'FINISHED'})
            worst = 0.0
            for k in range(0, frames, 4):
                self.scene.frame_set(1 + k)
                x = (obj.matrix_world @ obj.pose.bones["Hips"].head).x
                expected = 0.5 * 0.1 * math.sin(2 * math.pi * FREQ * k / 30.0) if root_motion else 0.0
                worst = max(worst, abs(x - expected))
            self.assertLess(worst, 1e-4, "root_motion=%s" % root_motion)
            curves = compat.action_fcurves(obj.animation_data.action)
            has_location = any(fc.data_path.endswith("location") for fc in curves)
            self.assertEqual(has_location, root_motion)


class Reports(BakeTestCase):
    def test_missing_bvh(self):
        obj = training_armature()
        bpy.context.view_layer.objects.active = obj
        self.assertReports("not found", bpy.ops.coverbal.bake_bvh, filepath=os.path.join(self.tmp, "nope.bvh"))
        self.assertIsNone(obj.animation_data)

    def test_malformed_bvh(self):
        bad = os.path.join(self.tmp, "bad.bvh")
        with open(bad, "w") as fh:
            fh.write("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0\n")
        obj = training_armature()
        bpy.context.view_layer.objects.active = obj
        msg = self.assertReports("cannot read BVH", bpy.ops.coverbal.bake_bvh, filepath=bad)
        self.assertIn("bad.bvh", msg)

    def test_armature_without_matching_bones(self):
        bpy.ops.object.armature_add()
        self.assertReports("no bone of the bone map matches", bpy.ops.coverbal.bake_bvh, filepath=self.bvh)

    def test_missing_mapped_bone_warns_and_bakes_the_rest(self):
        obj = training_armature()
        bpy.context.view_layer.objects.active = obj
        bpy.ops.coverbal.auto_bone_map()
        next(i for i in obj.coverbal.bone_map if i.source == "LeftHand").target = "NoSuchBone"
        self.assertEqual(self.bake(obj), {'FINISHED'})
        paths = {fc.data_path for fc in compat.action_fcurves(obj.animation_data.action)}
        self.assertEqual(len(paths), len(bonemap.TRAINING_JOINTS) - 1)

    def test_no_armature_poll_says_why(self):
        bpy.ops.object.empty_add()
        with self.assertRaises(RuntimeError) as ctx:
            bpy.ops.coverbal.bake_bvh(filepath=self.bvh)
        self.assertIn("Select an armature", str(ctx.exception))


class StripLinks(BakeTestCase):
    def add_strip(self, name, path, frame_start=1, channel=1):
        from coverbal.blender import compat
        return support.new_sound_strip(self.scene, name, path, channel, frame_start)

    def link(self, obj, strip):
        bpy.context.view_layer.objects.active = obj
        self.assertEqual(bpy.ops.coverbal.link_strip(strip=strip.name), {'FINISHED'})
        return self.scene.coverbal.links[self.scene.coverbal.link_index]

    def test_link_and_request_timing(self):
        from coverbal.blender import linkbake
        self.scene.render.fps, self.scene.render.fps_base = 24, 1.001
        obj = training_armature()
        strip = self.add_strip("Speech", self.wav, frame_start=5)
        strip.frame_offset_start = 12
        strip.frame_offset_end = 6
        link = self.link(obj, strip)
        self.assertEqual((link.armature, link.strip), (obj, "Speech"))
        self.assertEqual(self.link(obj, strip), link)  # linking twice does not duplicate
        self.assertEqual(len(self.scene.coverbal.links), 1)
        self.assertTrue(len(obj.coverbal.bone_map))  # bone map auto-filled on link
        request = linkbake.strip_request(self.scene, link)
        self.assertEqual(request.timing.frame_final_start, 17)
        self.assertAlmostEqual(request.timing.audible_seconds()[0], 12 * 1.001 / 24)
        self.assertEqual(request.timing.frame_count, strip.frame_final_duration)

    def test_the_body_of_a_character_counts_as_the_character(self):
        """An artist clicks the character's body, not its armature: a mesh deformed by the armature (modifier) or
        parented to it (a prop on a bone) is that character; an unrelated mesh is not, and + says why."""
        obj = training_armature()
        strip = self.add_strip("Speech", self.wav)
        body = bpy.data.objects.new("Body", bpy.data.meshes.new("Body"))
        self.scene.collection.objects.link(body)
        body.modifiers.new("Armature", 'ARMATURE').object = obj
        prop = bpy.data.objects.new("Hat", bpy.data.meshes.new("Hat"))
        self.scene.collection.objects.link(prop)
        prop.parent, prop.parent_type, prop.parent_bone = obj, 'BONE', "Spine3"
        for clicked in (body, prop):
            bpy.context.view_layer.objects.active = clicked
            self.assertTrue(bpy.ops.coverbal.link_strip.poll(), clicked.name)
            self.assertEqual(bpy.ops.coverbal.link_strip(strip=strip.name), {'FINISHED'})
            self.assertEqual(self.scene.coverbal.links[self.scene.coverbal.link_index].armature, obj)
        self.assertEqual(len(self.scene.coverbal.links), 1)  # the same character, linked once
        stranger = bpy.data.objects.new("Table", bpy.data.meshes.new("Table"))
        self.scene.collection.objects.link(stranger)
        bpy.context.view_layer.objects.active = stranger
        self.assertFalse(bpy.ops.coverbal.link_strip.poll())
        with self.assertRaises(RuntimeError) as ctx:
            bpy.ops.coverbal.link_strip(strip=strip.name)
        self.assertIn("its armature or its body", str(ctx.exception))

    def test_bad_models_are_reported_and_touch_nothing(self):
        obj = training_armature()
        mine = user_action(obj)
        link = self.link(obj, self.add_strip("Speech", self.wav))
        link.model_path = os.path.join(self.tmp, "missing.cvb")
        self.assertReports("model file not found", bpy.ops.coverbal.bake_gestures)
        model = os.path.join(self.tmp, "empty.cvb")
        open(model, "wb").close()
        link.model_path = model
        self.assertReports("not a model file", bpy.ops.coverbal.bake_gestures)
        self.assertEqual(obj.animation_data.action, mine)  # nothing touched
        self.assertEqual(len(obj.animation_data.nla_tracks), 0)

    def test_strip_without_file(self):
        gone = os.path.join(self.tmp, "gone.wav")
        shutil.copy(self.wav, gone)
        obj = training_armature()
        self.link(obj, self.add_strip("Gone", gone))
        os.remove(gone)
        self.assertReports("not found", bpy.ops.coverbal.bake_gestures)

    def test_unreadable_audio(self):
        junk = os.path.join(self.tmp, "junk.wav")
        shutil.copy(self.wav, junk)
        obj = training_armature()
        self.link(obj, self.add_strip("Junk", junk))
        with open(junk, "wb") as fh:
            fh.write(b"RIFF\x10\x00\x00\x00WAVEjunk" + bytes(64))
        self.assertReports("cannot read audio", bpy.ops.coverbal.bake_gestures)

    def test_link_removed_strip(self):
        obj = training_armature()
        strip = self.add_strip("Speech", self.wav)
        self.link(obj, strip)
        from coverbal.blender import compat
        compat.top_strips(self.scene).remove(strip)
        self.assertReports("not found", bpy.ops.coverbal.bake_gestures)

    def test_two_characters_two_strips_bake_all(self):
        a, b = training_armature("A"), training_armature("B")
        self.link(a, self.add_strip("SpeechA", self.wav, 1, 1))
        self.link(b, self.add_strip("SpeechB", self.wav, 50, 2))
        self.assertEqual([(l.armature.name, l.strip) for l in self.scene.coverbal.links],
                         [("A", "SpeechA"), ("B", "SpeechB")])
        self.assertEqual(bpy.ops.coverbal.bake_all(), {'FINISHED'})  # with the bundled demo model
        self.assertEqual(a.animation_data.action.name, "A: SpeechA")  # whose action it is, in its name
        self.assertEqual(b.animation_data.action.name, "B: SpeechB")
        self.assertEqual(a.animation_data.action.frame_range[0], 1.0)
        self.assertEqual(b.animation_data.action.frame_range[0], 50.0)

    def test_gesture_operators_poll_without_links(self):
        training_armature()
        for op in (bpy.ops.coverbal.bake_gestures, bpy.ops.coverbal.bake_all):
            with self.assertRaises(RuntimeError) as ctx:
                op()
            self.assertIn("Link an armature", str(ctx.exception))
        with self.assertRaises(RuntimeError) as ctx:
            bpy.ops.coverbal.link_strip()
        self.assertIn("no sound strip", str(ctx.exception))

    def test_audio_check_and_decoding_without_aud(self):
        """Where this Blender has no `aud` module (Debian 13's Blender, PyPI's bpy 4.2) the check and the decoding
        go through the native reader: a readable file passes and decodes like aud does, an unreadable one is
        refused naming it. Simulated here by hiding `aud`."""
        import builtins
        from coverbal.blender import audio, bake, linkbake
        from coverbal.core import pipeline
        real_import = builtins.__import__

        def no_aud(name, *args, **kwargs):
            if name == "aud":
                raise ImportError("No module named 'aud'")
            return real_import(name, *args, **kwargs)
        bad = os.path.join(self.tmp, "notes.wav")
        with open(bad, "w") as fh:
            fh.write("not audio\n" * 50)
        builtins.__import__ = no_aud
        try:
            self.assertIsNone(linkbake.check_audio_readable(self.wav))
            with self.assertRaises(pipeline.SourceError) as ctx:
                linkbake.check_audio_readable(bad)
            self.assertIn("notes.wav", str(ctx.exception))
            self.assertIn("no 'aud' module", str(ctx.exception))
            native_samples, rate = audio.decode_audio(self.wav, 16000)
            with self.assertRaises(bake.BakeError) as ctx:
                audio.decode_audio(bad, 16000)
            self.assertIn("notes.wav", str(ctx.exception))
        finally:
            builtins.__import__ = real_import
        self.assertEqual(rate, 16000)
        if getattr(bpy.app.build_options, "audaspace", True):
            # a whole bake without aud, as on Debian 13's Blender
            obj = training_armature()
            support.new_sound_strip(self.scene, "Speech", self.wav, 1, 1)
            bpy.context.view_layer.objects.active = obj
            self.assertEqual(bpy.ops.coverbal.link_strip(strip="Speech"), {'FINISHED'})
            builtins.__import__ = no_aud
            try:
                self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
            finally:
                builtins.__import__ = real_import
            self.assertIsNotNone(obj.animation_data.action)
            self.assertIsNone(linkbake.check_audio_readable(self.wav))
            aud_samples, _ = audio.decode_audio(self.wav, 16000)
            n = min(len(aud_samples), len(native_samples))
            self.assertLess(abs(len(aud_samples) - len(native_samples)), 16)
            # two resamplers: equal to a small fraction of the signal
            self.assertLess(np.sqrt(np.mean((aud_samples[:n] - native_samples[:n]) ** 2)),
                            0.05 * np.sqrt(np.mean(aud_samples[:n] ** 2)))

    def test_aud_decoding_fallback(self):
        support.require_audaspace()
        try:
            import aud  # noqa: F401
        except ImportError:
            self.skipTest("no aud module in this Blender (Debian 13's): decode_audio uses the native reader "
                          "(test_audio_check_and_decoding_without_aud)")
        from coverbal.blender import audio, bake
        samples, rate = audio.decode_audio_with_aud(self.wav, 8000)
        self.assertEqual(rate, 8000)
        self.assertLess(abs(len(samples) - 3 * 8000), 8000 * 0.01)
        spectrum = np.abs(np.fft.rfft(samples[:8000]))
        self.assertAlmostEqual(np.argmax(spectrum) * rate / 8000, 220, delta=2)
        with self.assertRaises(bake.BakeError):
            audio.decode_audio_with_aud(os.path.join(self.tmp, "nope.wav"))


class BakeGesturesWiring(BakeTestCase):
    """The operator side of Bake Gestures with a stand-in generator (the real one does not exist yet): the
    generator is handed the strip's timing, and its motion lands from the first audible frame, as an
    action named after the strip, with the gesture track shown above the sound."""

    def test_generated_motion_is_baked_at_the_strip(self):
        from coverbal.blender import compat, linkbake, links
        from coverbal.core import pipeline
        obj = training_armature()
        strip = support.new_sound_strip(self.scene, "Speech", self.wav, 1, 5)
        strip.frame_offset_start, strip.frame_offset_end = 12, 6
        bpy.context.view_layer.objects.active = obj
        bpy.ops.coverbal.link_strip(strip="Speech")
        self.scene.coverbal.links[0].model_path = self.bvh  # any existing file passes the model check
        seen = []

        def stand_in(request, progress=None):
            seen.append(request)
            motion = pipeline.source_motion_from_bvh(self.bvh, fps=request.timing.fps)
            n = min(motion.frames, request.timing.frame_count)
            labels = (np.arange(n) // 10) % 2
            return retarget.SourceMotion(motion.skeleton, motion.fps, motion.world_rotations[:n],
                                         motion.root_positions[:n], labels.astype(np.int8))

        saved = linkbake.pipeline.generate_for_strip
        linkbake.pipeline.generate_for_strip = stand_in
        try:
            self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
            self.assertEqual(bpy.ops.coverbal.bake_all(), {'FINISHED'})  # re-bake replaces
        finally:
            linkbake.pipeline.generate_for_strip = saved
        request = seen[0]
        self.assertEqual(request.audio_path, self.wav)
        self.assertEqual((request.timing.frame_final_start, request.timing.fps), (17, 30.0))
        action = obj.animation_data.action
        self.assertEqual(action.name, "Speaker: Speech")
        self.assertEqual([a.name for a in bpy.data.actions], ["Speaker: Speech"])
        n = min(int(BVH_SECONDS * 30) + 1, strip.frame_final_duration)
        self.assertEqual(tuple(action.frame_range), (17.0, 16.0 + n))
        labels = links.read_track(self.scene, self.scene.coverbal.links[0], 17, n)
        np.testing.assert_array_equal(labels, (np.arange(n) // 10) % 2)


class BakeGesturesEndToEnd(BakeTestCase):
    """The real pipeline through the operators with the bundled demo model: speech in, keys out, the
    gesture track shown, edited, and resynthesized."""

    def test_bake_edit_resynthesize(self):
        from coverbal.blender import annotations, compat, links
        self.scene.render.fps, self.scene.render.fps_base = 24, 1.001
        obj = training_armature()
        mine = user_action(obj)
        clip = os.path.join(support.ROOT, "assets", "speech", "jfk.flac")  # real speech, committed
        strip = support.new_sound_strip(self.scene, "Speech", clip, 1, 5)
        strip.frame_offset_start = 6
        bpy.context.view_layer.objects.active = obj
        bpy.ops.coverbal.link_strip(strip="Speech")
        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        action = obj.animation_data.action
        self.assertEqual(action.name, "Speaker: Speech")
        n = strip.frame_final_duration
        self.assertEqual(tuple(action.frame_range), (11.0, 10.0 + n))
        self.assertIn(mine.name, [t.strips[0].action.name for t in obj.animation_data.nla_tracks])  # stashed
        link = self.scene.coverbal.links[0]
        labels = links.read_track(self.scene, link, 11, n)
        self.assertEqual(len(labels), n)
        # The artist marks the middle third as gesture and the rest as rest, then resynthesizes.
        edited = np.zeros(n, dtype=np.int8)
        edited[n // 3: 2 * n // 3] = 1
        annotations.write_channel(self.scene, link.track_channel, edited, 11)
        self.assertEqual(bpy.ops.coverbal.resynthesize(), {'FINISHED'})
        self.assertEqual([a.name for a in bpy.data.actions if "Speech" in a.name], ["Speaker: Speech"])
        hand = obj.pose.bones["RightHand"]
        heights = []
        for f in range(11, 11 + n):
            self.scene.frame_set(f)
            heights.append((obj.matrix_world @ hand.head).z)
        heights = np.array(heights)
        self.assertGreater(heights[n // 3 + 8: 2 * n // 3 - 4].mean(), heights[:n // 3 - 8].mean() + 0.05)

    def linked_to_real_speech(self):
        """The training armature linked to a strip of assets/speech/jfk.flac (real speech, committed)."""
        obj = training_armature()
        clip = os.path.join(support.ROOT, "assets", "speech", "jfk.flac")
        support.new_sound_strip(self.scene, "Speech", clip, 1, 1)
        bpy.context.view_layer.objects.active = obj
        bpy.ops.coverbal.link_strip(strip="Speech")
        return obj, self.scene.coverbal.links[0]

    def test_beat_timing_bake_and_resynthesize(self):
        """Beat timing on a link: same label track, different (re-timed) keys; Resynthesize decodes the speech
        for it too."""
        from coverbal.blender import compat, links
        obj, link = self.linked_to_real_speech()

        def wrist_track():
            hand = obj.pose.bones["RightHand"]
            out = []
            for f in range(1, 200, 3):
                self.scene.frame_set(f)
                out.append(tuple(obj.matrix_world @ hand.head))
            return np.array(out)

        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        plain, plain_labels = wrist_track(), links.read_track(self.scene, link, 1, 200)
        link.beat_timing = True
        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        timed = wrist_track()
        np.testing.assert_array_equal(links.read_track(self.scene, link, 1, 200), plain_labels)
        self.assertGreater(np.abs(timed - plain).max(), 0.005)  # metres: re-timed somewhere
        self.assertEqual(bpy.ops.coverbal.resynthesize(), {'FINISHED'})
        np.testing.assert_allclose(wrist_track(), timed, atol=1e-4)  # same track, same timing

    def test_gesture_amount_shifts_the_track(self):
        """A link's Gesture Amount: -1 leaves (almost) no gesture, 1 (almost) all, more never means less, 0 is the
        model's own; Bake Gestures and Bake All honour it; the slider's range is the core's."""
        from coverbal.blender import links
        from coverbal.core import native
        obj, link = self.linked_to_real_speech()
        cb = native.load()
        prop = link.bl_rna.properties["gesture_amount"]
        self.assertEqual((prop.hard_min, prop.hard_max), (cb.GESTURE_AMOUNT_MIN, cb.GESTURE_AMOUNT_MAX))
        n = 300
        shares = {}
        for amount in (0.0, -1.0, -0.5, 0.5, 1.0):
            link.gesture_amount = amount
            self.assertEqual(bpy.ops.coverbal.bake_gestures(edited_track='REPLACE'), {'FINISHED'})
            shares[amount] = float(np.mean(links.read_track(self.scene, link, 1, n) > 0))
        ordered = [shares[a] for a in sorted(shares)]
        self.assertEqual(ordered, sorted(ordered), shares)
        self.assertLess(shares[-1.0], 0.05, shares)
        self.assertGreater(shares[1.0], 0.95, shares)
        self.assertTrue(0.05 < shares[0.0] < 0.95, shares)
        link.gesture_amount = -1.0
        self.assertEqual(bpy.ops.coverbal.bake_all(edited_track='REPLACE'), {'FINISHED'})
        self.assertLess(float(np.mean(links.read_track(self.scene, link, 1, n) > 0)), 0.05)

    def test_resynthesize_needs_a_bake_first(self):
        from coverbal.blender import compat
        obj = training_armature()
        support.new_sound_strip(self.scene, "Speech", self.wav, 1, 1)
        bpy.context.view_layer.objects.active = obj
        bpy.ops.coverbal.link_strip(strip="Speech")
        self.assertReports("no gesture track yet", bpy.ops.coverbal.resynthesize)


class GestureTrack(BakeTestCase):
    def test_write_edit_read_back(self):
        from coverbal.blender import annotations, compat
        support.new_sound_strip(self.scene, "Speech", self.wav, 1, 10)
        compat.new_color_strip(self.scene, "artist", 2, 20, 40)  # channel 2 is busy
        channel = annotations.free_channel(self.scene, 1)
        self.assertEqual(channel, 3)
        self.assertEqual(annotations.free_channel(self.scene, 1, taken={3}), 4)  # another link's track
        rng = np.random.default_rng(8)
        labels = (np.convolve(rng.random(80) > 0.5, np.ones(5), "same") > 2).astype(np.int8)
        annotations.write_channel(self.scene, channel, labels, 15)
        np.testing.assert_array_equal(annotations.read_channel(self.scene, channel, 15, 80), labels)
        written = annotations.channel_signature(self.scene, channel)
        # Re-writing replaces the channel's strips only.
        annotations.write_channel(self.scene, channel, labels, 15)
        self.assertEqual(len(annotations.channel_spans(self.scene, channel)), len(annotations._labelled_runs(labels)))
        self.assertIsNotNone(compat.find_strip(self.scene, "artist"))
        self.assertEqual(annotations.channel_signature(self.scene, channel), written)
        # The artist deletes the first span, adds one by hand and moves another.
        strips = annotations.channel_spans(self.scene, channel)
        edited = labels.copy()
        first = strips[0]
        edited[first.frame_final_start - 15:first.frame_final_end - 15] = 0
        compat.top_strips(self.scene).remove(first)
        compat.new_color_strip(self.scene, "mine", channel, 15 + 78, 15 + 80)
        edited[78:80] = 1
        moved = strips[1]
        edited[moved.frame_final_start - 15:moved.frame_final_end - 15] = 0
        moved.frame_start += 1
        edited[moved.frame_final_start - 15:moved.frame_final_end - 15] = 1
        np.testing.assert_array_equal(annotations.read_channel(self.scene, channel, 15, 80), edited)
        self.assertNotEqual(annotations.channel_signature(self.scene, channel), written)

    def test_hand_made_spans_alone_count(self):
        """Every generated span deleted, one untagged colour strip added: it is the whole track (it used to count
        only while a tagged strip was left in the channel); an empty channel is all rest."""
        from coverbal.blender import annotations, compat
        annotations.write_channel(self.scene, 3, np.array([0, 1, 1, 0, 1], dtype=np.int8), 1,
                                  tags={annotations.GESTURE_TAG: "Speech"})
        for s in annotations.channel_spans(self.scene, 3):
            compat.top_strips(self.scene).remove(s)
        np.testing.assert_array_equal(annotations.read_channel(self.scene, 3, 1, 5), np.zeros(5))
        compat.new_color_strip(self.scene, "by hand", 3, 4, 6)
        compat.new_color_strip(self.scene, "elsewhere", 4, 1, 3)  # another channel: not this track
        np.testing.assert_array_equal(annotations.read_channel(self.scene, 3, 1, 5), [0, 0, 0, 1, 1])

    def test_levels_of_an_activity_model(self):
        """Three labels: each non-zero level is its own strip, named and coloured by level, and reads back;
        an artist's untagged strip counts as level 1, overlaps take the higher level."""
        from coverbal.blender import annotations, compat
        support.new_sound_strip(self.scene, "Speech", self.wav, 1, 10)
        labels = np.array([0] * 5 + [1] * 6 + [2] * 4 + [1] * 3 + [0] * 2 + [2] * 5, dtype=np.int8)
        names = ["rest", "low activity", "high activity"]
        channel = 2
        annotations.write_channel(self.scene, channel, labels, 1, names)
        strips = annotations.channel_spans(self.scene, channel)
        self.assertEqual([s[annotations.LABEL_TAG] for s in strips], [1, 2, 1, 2])
        self.assertTrue(strips[1].name.startswith("High activity"))
        self.assertNotEqual(annotations.span_look(strips[0]), annotations.span_look(strips[1]))
        np.testing.assert_array_equal(annotations.read_channel(self.scene, channel, 1, len(labels)), labels)
        compat.new_color_strip(self.scene, "mine", channel, 1, 4)  # the artist adds a span in the rest
        edited = labels.copy()
        edited[0:3] = 1
        np.testing.assert_array_equal(annotations.read_channel(self.scene, channel, 1, len(labels)), edited)
        # A label the model does not know is refused by Resynthesize's pipeline, not passed on.
        from coverbal.core import models, pipeline, timing
        t = timing.StripTiming(1.0, 1, 1 + len(labels), 24.0, 0.0)
        with self.assertRaisesRegex(pipeline.SourceError, "label 2"):
            pipeline.resynthesize_for_strip(pipeline.GenerationRequest("Speech", "", t, models.resolve_model_path("")),
                                            labels)


if __name__ == "__main__":
    support.run([NonDestructive, Timing, RootMotion, Reports, StripLinks, BakeGesturesWiring, BakeGesturesEndToEnd,
                 GestureTrack])

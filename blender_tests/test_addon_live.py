# SPDX-License-Identifier: GPL-3.0-or-later
"""Live Gestures (addon/coverbal/blender/ops_live.py, core/live.py): the selected link's sound strip spoken into the
core's live session and the armature posed as the poses come; from a script the strip is the live source, fed as
fast as the session computes. The poses shown move the rig; Record writes
what was seen as an action with one key per scene frame of the strip; the artist's action and pose come back; undo
removes the recording; a missing strip is refused by name. A microphone as the live source: an ALSA capture device
made for the test in this Blender's own (hermetic) HOME plays jfk.flac's samples; the poses it gives are those of the
same samples fed as a recording, Record writes them from the current frame, and a missing device or a script without
seconds is refused, the artist's action untouched.

The scene: a training-skeleton armature with an action of the artist's, the committed jfk.flac at frame 20, 24 fps;
the bundled demo model.
"""
import os
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blender_test_support as support  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import coverbal  # noqa: E402
import test_addon_bake as fixtures  # noqa: E402

CLIP = os.path.join(support.ROOT, "assets", "speech", "jfk.flac")


def setUpModule():
    coverbal.register()


def tearDownModule():
    coverbal.unregister()


class LiveGestures(unittest.TestCase):
    def setUp(self):
        support.require_audaspace()  # the strip's speech is decoded by Blender's aud, as for a bake
        bpy.ops.wm.read_factory_settings(use_empty=True)
        self.scene = bpy.context.scene
        self.scene.render.fps, self.scene.render.fps_base = 24, 1.0
        self.obj = fixtures.training_armature()
        self.user = fixtures.user_action(self.obj)
        self.strip = support.new_sound_strip(self.scene, "Speech", CLIP, 1, 20)
        bpy.context.view_layer.objects.active = self.obj
        self.assertEqual(bpy.ops.coverbal.link_strip(strip=self.strip.name), {'FINISHED'})

    def test_the_strip_as_live_source_poses_the_rig_and_records_what_was_seen(self):
        from coverbal.blender import ops_live
        link = self.scene.coverbal.links[self.scene.coverbal.link_index]
        run = ops_live.LiveRun(bpy.context, link, pace=False)
        self.assertLessEqual(run.stream.latency_s, 0.4 + 0.5 / 15 + 1e-9)
        from coverbal.core import live, native
        # The sound waits the core's send delay (the latency and its margin for compute) and the chunk the thread
        # pushes once it has been spoken.
        self.assertAlmostEqual(run.stream.send_delay_s, run.stream.latency_s + native.load().SEND_MARGIN_S, places=12)
        self.assertAlmostEqual(run.stream.sound_delay_s, run.stream.send_delay_s + live.CHUNK_S, places=12)
        hand = self.obj.pose.bones["RightForeArm"]
        rest = tuple(hand.rotation_quaternion)
        seen = []
        run.start()
        self.assertIsNone(self.obj.animation_data.action)  # cleared while live, so the live pose shows
        while True:  # wait for poses or the end, apply the newest: what the timer does, without waiting for time
            run.stream.wait()
            going = run.step()
            seen.append(tuple(hand.rotation_quaternion))
            if not going:
                break
        self.assertGreater(run.applied, 5)
        self.assertGreater(max(np.abs(np.subtract(q, rest)).max() for q in seen), 0.05)  # the forearm moved
        frames = sum(len(p) for p in run.recorded)
        duration = run.stream.duration_s
        self.assertLessEqual(abs(frames - duration * 24), 3)
        action = run.finish(record=True)
        self.assertIsNotNone(action)
        self.assertEqual(tuple(hand.rotation_quaternion), rest)  # the pose given back
        self.assertIn(" (live)", action.name)
        self.assertIs(self.obj.animation_data.action, action)  # as a bake: the new action active, the artist's stashed
        self.assertIn(self.user.name, [s.action.name for t in self.obj.animation_data.nla_tracks for s in t.strips])
        fc = [c for c in coverbal.blender.compat.action_fcurves(action)
              if c.data_path.endswith('"RightForeArm"].rotation_quaternion')]
        self.assertEqual(len(fc), 4)
        keys = [k.co[0] for k in fc[0].keyframe_points]
        self.assertEqual(keys[0], self.strip.frame_final_start)
        self.assertEqual(len(keys), frames)

    def test_operator_records_undo_removes_it_and_the_artists_action_stays(self):
        # As test_addon_bake's undo test: push the state before, run with the undo flag, and look everything up
        # again by name afterwards (Python references to ID data are invalid after an undo).
        name = self.obj.name
        bpy.ops.ed.undo_push(message="before live")
        self.assertEqual(bpy.ops.coverbal.live_gestures('EXEC_DEFAULT', True, record=True), {'FINISHED'})
        recorded = [a.name for a in bpy.data.actions if a.name.endswith(" (live)")]
        self.assertEqual(len(recorded), 1)
        bpy.ops.ed.undo()
        self.assertEqual([a.name for a in bpy.data.actions if a.name.endswith(" (live)")], [])
        obj = bpy.data.objects[name]
        self.assertEqual(obj.animation_data.action.name, "UserAnim")

    def test_without_record_nothing_is_written(self):
        before = sorted(a.name for a in bpy.data.actions)
        self.assertEqual(bpy.ops.coverbal.live_gestures(record=False), {'FINISHED'})
        self.assertEqual(sorted(a.name for a in bpy.data.actions), before)
        self.assertEqual(self.obj.animation_data.action, self.user)

    def test_a_missing_strip_is_refused_by_name(self):
        self.scene.sequence_editor.sequences.remove(self.strip) if hasattr(self.scene.sequence_editor, "sequences") \
            else self.scene.sequence_editor.strips.remove(self.strip)
        with self.assertRaises(RuntimeError) as ctx:
            bpy.ops.coverbal.live_gestures()
        self.assertIn("Speech", str(ctx.exception))


MIC = "coverbal_test_mic"
MUTED = "coverbal_test_muted_mic"  # plays only zeros


class LiveFromAMicrophone(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        # jfk.flac as 16-bit samples at the model's analysis rate, then silence: what the device plays.
        cls.played, why = support.microphone_playing(MIC, CLIP, tempfile.mkdtemp(), silent=MUTED)
        if cls.played is None:
            raise unittest.SkipTest(why)

    def setUp(self):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        self.scene = bpy.context.scene
        self.scene.render.fps, self.scene.render.fps_base = 24, 1.0
        self.scene.frame_current = 37
        self.obj = fixtures.training_armature()
        self.user = fixtures.user_action(self.obj)
        bpy.context.view_layer.objects.active = self.obj
        link = self.scene.coverbal.links.add()  # a link without a strip: the microphone needs none
        link.armature = self.obj
        self.scene.coverbal.link_index = len(self.scene.coverbal.links) - 1
        self.scene.coverbal.live_source = 'MICROPHONE'
        self.scene.coverbal.live_device = MIC

    def test_the_microphone_gives_the_poses_of_the_same_samples_recorded(self):
        from coverbal.blender import ops_live
        from coverbal.core import live, models
        link = self.scene.coverbal.links[self.scene.coverbal.link_index]
        run = ops_live.LiveRun(bpy.context, link, pace=False, seconds=4.0)
        self.assertEqual(run.stream.source.name, MIC)
        self.assertEqual(run.stream.source.rate, 16000.0)
        self.assertEqual(run.stream.duration_s, 4.0)
        run.start()
        run.run_to_end()
        got = np.concatenate(run.recorded)
        # The same 4 s fed as a recording, through the same session settings.
        model = models.load_model(models.resolve_model_path(""))
        same = live.LiveStream(model, live.SampleSource(self.played[:4 * 16000].astype(np.float32) / 32768, 16000.0,
                                                        pace=False),
                               preset=self.scene.coverbal.live_preset, fps=24.0, seed=int(link.seed))
        same.start()
        parts = []
        while not same.finished:
            same.wait()
            parts.append(same.drain()[1])
        same.stop()
        want = np.concatenate(parts)
        self.assertEqual(got.shape, want.shape)
        self.assertTrue(np.array_equal(got, want))
        self.assertLessEqual(abs(len(got) - 4 * 24), 2)
        self.assertGreater(np.ptp(got, axis=0).max(), 0.05)  # it moved
        action = run.finish(record=True)
        self.assertEqual(action.name, "%s: Microphone (live)" % self.obj.name)
        fc = [c for c in coverbal.blender.compat.action_fcurves(action)
              if c.data_path.endswith('"RightForeArm"].rotation_quaternion')]
        keys = [k.co[0] for k in fc[0].keyframe_points]
        self.assertEqual(keys[0], 37)  # from the frame that was current
        self.assertEqual(len(keys), len(got))
        self.assertFalse([w for w in run.warnings if "silence" in w], run.warnings)

    def test_a_muted_microphone_is_said_while_it_runs_and_once(self):
        """A device giving only zeros (muted, or macOS keeping the microphone from Blender) is reported as soon as
        the core takes it for silent (SILENT_INPUT_S), while the run goes on, and not again when it ends; a script's
        run, which nobody watches, gets it at the end."""
        from coverbal.blender import ops_live
        link = self.scene.coverbal.links[self.scene.coverbal.link_index]
        self.scene.coverbal.live_device = MUTED
        for watched in (True, False):
            run = ops_live.LiveRun(bpy.context, link, pace=False, seconds=2.0)
            run.start()
            run.run_to_end()
            said = run.new_source_warnings() if watched else []
            run.finish(record=False)
            silent = [w for w in said + run.warnings if "digital silence" in w]
            self.assertEqual(len(silent), 1, (said, run.warnings))
            self.assertIn("'%s'" % MUTED, silent[0])
            self.assertEqual(bool(said), watched)
            if watched:
                self.assertEqual(run.new_source_warnings(), [])
        self.assertEqual(self.obj.animation_data.action, self.user)

    def test_the_operator_records_from_the_microphone_and_undo_removes_it(self):
        name = self.obj.name
        bpy.ops.ed.undo_push(message="before live")
        self.assertEqual(bpy.ops.coverbal.live_gestures('EXEC_DEFAULT', True, record=True, seconds=2.0), {'FINISHED'})
        self.assertEqual([a.name for a in bpy.data.actions if a.name.endswith(" (live)")],
                         ["%s: Microphone (live)" % name])
        bpy.ops.ed.undo()
        self.assertEqual([a.name for a in bpy.data.actions if a.name.endswith(" (live)")], [])
        self.assertEqual(bpy.data.objects[name].animation_data.action.name, "UserAnim")

    def test_the_strip_and_the_microphone_record_two_actions_and_a_new_take_replaces_its_own(self):
        support.require_audaspace()
        strip = support.new_sound_strip(self.scene, "Speech", CLIP, 1, 20)
        link = self.scene.coverbal.links[self.scene.coverbal.link_index]
        link.strip = strip.name
        self.scene.coverbal.live_source = 'STRIP'
        self.assertEqual(bpy.ops.coverbal.live_gestures(record=True), {'FINISHED'})
        self.scene.coverbal.live_source = 'MICROPHONE'
        for _ in range(2):
            self.assertEqual(bpy.ops.coverbal.live_gestures(record=True, seconds=1.0), {'FINISHED'})
        name = self.obj.name
        self.assertEqual(sorted(a.name for a in bpy.data.actions if a.name.endswith(" (live)")),
                         ["%s: Microphone (live)" % name, "%s: Speech (live)" % name])

    def test_a_script_must_give_seconds_and_a_missing_device_is_named(self):
        with self.assertRaises(RuntimeError) as ctx:
            bpy.ops.coverbal.live_gestures(record=True)
        self.assertIn("needs seconds", str(ctx.exception))
        self.scene.coverbal.live_device = "no_such_microphone"
        with self.assertRaises(RuntimeError) as ctx:
            bpy.ops.coverbal.live_gestures(record=True, seconds=1.0)
        self.assertIn("no_such_microphone", str(ctx.exception))
        self.assertIn(MIC, str(ctx.exception))  # the devices there are
        self.assertEqual(self.obj.animation_data.action, self.user)
        self.assertEqual([a.name for a in bpy.data.actions if a.name.endswith(" (live)")], [])


if __name__ == "__main__":
    support.run([LiveGestures, LiveFromAMicrophone])

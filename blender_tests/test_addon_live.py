# SPDX-License-Identifier: GPL-3.0-or-later
"""Live Gestures (addon/coverbal/blender/ops_live.py, core/live.py): the selected link's sound strip spoken into the
core's live session and the armature posed as the poses come; from a script the strip is the live source, fed as
fast as the session computes. The poses shown move the rig; Record writes
what was seen as an action with one key per scene frame of the strip; the artist's action and pose come back; undo
removes the recording; a missing strip is refused by name.

The scene: a training-skeleton armature with an action of the artist's, the committed jfk.flac at frame 20, 24 fps;
the bundled demo model.
"""
import os
import sys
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


if __name__ == "__main__":
    support.run([LiveGestures])

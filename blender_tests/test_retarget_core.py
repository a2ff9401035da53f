# SPDX-License-Identifier: GPL-3.0-or-later
"""Retarget maths, bone maps and strip timing of the add-on's bpy-free core, checked against Blender.

Oracles: mathutils for quaternion maths; Blender's own pose evaluation for the retarget (a synthetic
source skeleton baked onto an armature with different bone rolls, an unmapped twist bone and a rotated,
scaled object must reproduce the source's world bone directions and world rotation deltas); a real sound
strip's frame fields for the timing maths.
"""
import math
import os
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import armatures  # noqa: E402
import blender_test_support as support  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402
from mathutils import Euler, Matrix, Quaternion, Vector  # noqa: E402

from coverbal.core import bonemap, quaternions as quat, retarget, timing  # noqa: E402

RNG = np.random.default_rng(20140505)


def random_quaternions(n):
    q = RNG.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


class Quaternions(unittest.TestCase):
    def test_multiply_rotate_matrix_match_mathutils(self):
        a, b = random_quaternions(50), random_quaternions(50)
        v = RNG.normal(size=(50, 3))
        ab = quat.multiply(a, b)
        for i in range(50):
            qa, qb = Quaternion(a[i]), Quaternion(b[i])
            ref = qa @ qb
            # mathutils stores single precision floats.
            self.assertLess(quat.angle_between(ab[i], np.array(ref)), 1e-6)
            np.testing.assert_allclose(quat.rotate(a[i], v[i]), np.array(qa @ Vector(v[i])), atol=1e-5)
            m = np.array(qa.to_matrix())
            np.testing.assert_allclose(quat.to_matrix(a[i]), m, atol=1e-6)
            self.assertLess(quat.angle_between(quat.from_matrix(quat.to_matrix(a[i])), a[i]), 1e-6)

    def test_from_two_vectors_including_opposite(self):
        for a, b in [((0, 0, 1), (1, 0, 0)), ((0, 1, 0), (0, -1, 0)), ((1, 2, 3), (-1, -2, -3)),
                     ((1, 0, 0), (1, 0, 0))]:
            q = quat.from_two_vectors(a, b)
            got = quat.rotate(q, np.array(a, dtype=float))
            np.testing.assert_allclose(got / np.linalg.norm(got), np.array(b) / np.linalg.norm(b), atol=1e-9)

    def test_make_continuous(self):
        q = random_quaternions(1)[0]
        seq = np.array([q, -q, q, -q])
        c = quat.make_continuous(seq)
        self.assertTrue(np.all(np.sum(c[1:] * c[:-1], axis=1) > 0))

    def test_bvh_to_blender_conversion(self):
        np.testing.assert_allclose(retarget.bvh_to_blender_positions([1.0, 2.0, 3.0], 1.0), [1.0, -3.0, 2.0])
        # A BVH rotation of 90 degrees about its Y (up) axis is a rotation about Blender's Z.
        q = quat.from_axis_angle([0, 1, 0], np.pi / 2)
        c = retarget.bvh_to_blender_rotations(q)
        self.assertLess(quat.angle_between(c, quat.from_axis_angle([0, 0, 1], np.pi / 2)), 1e-12)


class BoneMaps(unittest.TestCase):
    GENEA = ["b_root", "b_spine0", "b_spine1", "b_spine2", "b_spine3", "b_neck0", "b_r_shoulder", "p_r_scap",
             "b_r_arm", "b_r_arm_twist", "b_r_forearm", "b_r_wrist_twist", "b_r_wrist", "b_l_shoulder",
             "p_l_scap", "b_l_arm", "b_l_arm_twist", "b_l_forearm", "b_l_wrist_twist", "b_l_wrist"]

    def test_presets_are_complete(self):
        for preset in bonemap.RIG_PRESETS:
            mapping, unmapped = preset.bones, preset.unmapped
            self.assertFalse(set(mapping) & unmapped, preset)
            self.assertEqual(set(mapping) | unmapped, set(bonemap.TRAINING_JOINTS), preset)

    def test_short_labels_for_narrow_rows(self):
        self.assertEqual(bonemap.joint_label("RightForeArm"), "ForeArm R")
        self.assertEqual(bonemap.joint_label("LeftShoulder"), "Shoulder L")
        self.assertEqual(bonemap.joint_label("Spine2"), "Spine2")
        self.assertEqual(bonemap.joint_label("Right"), "Right")  # no joint name after the side: left as it is
        labels = [bonemap.joint_label(j) for j in bonemap.TRAINING_JOINTS]
        self.assertEqual(len(set(labels)), len(labels))  # rows stay told apart
        self.assertEqual(bonemap.preset_short_label("MIXAMO"), "Mixamo")
        self.assertEqual(bonemap.preset_short_label("nope", "Rig"), "Rig")

    def test_genea_detected(self):
        mapping, preset = bonemap.auto_map(self.GENEA)
        self.assertEqual(preset, "GENEA")
        self.assertEqual(mapping["RightHand"], "b_r_wrist")
        self.assertEqual(mapping["LeftForeArm"], "b_l_forearm")

    def test_mixamo_with_other_namespace(self):
        names = [n.replace("mixamorig:", "mixamorig7:") for n in bonemap.PRESETS["MIXAMO"].bones.values()]
        mapping, preset = bonemap.auto_map(names + ["mixamorig7:Neck"])
        self.assertEqual(preset, "MIXAMO")
        self.assertEqual(mapping["Spine3"], "mixamorig7:Spine2")
        self.assertEqual(len(mapping), 12)

    def test_heuristics_on_unreal_style_names(self):
        names = ["root", "pelvis", "spine_01", "spine_02", "spine_03", "clavicle_l", "upperarm_l",
                 "upperarm_twist_01_l", "lowerarm_l", "hand_l", "index_01_l", "clavicle_r", "upperarm_r",
                 "lowerarm_r", "hand_r", "neck_01", "head", "thigh_l"]
        mapping = bonemap.heuristic_map(names)
        self.assertEqual(mapping["Hips"], "pelvis")
        self.assertEqual(mapping["Spine"], "spine_01")
        self.assertEqual(mapping["Spine3"], "spine_03")
        self.assertEqual(mapping["LeftArm"], "upperarm_l")
        self.assertEqual(mapping["LeftForeArm"], "lowerarm_l")
        self.assertEqual(mapping["RightHand"], "hand_r")
        self.assertEqual(mapping["LeftShoulder"], "clavicle_l")

    def test_rigify_generated_rig_detected(self):
        controls = list(bonemap.PRESETS["RIGIFY"].bones.values())
        others = ["root", "hips", "chest", "spine_fk", "spine_fk.001", "tweak_spine.003", "neck", "head",
                  "upper_arm_parent.L", "upper_arm_ik.L", "hand_ik.L", "MCH-upper_arm_parent.L"]
        others += ["%s-%s" % (prefix, b) for prefix in ("ORG", "DEF") for b in bonemap.PRESETS["RIGIFY_METARIG"].bones.values()]
        mapping, preset = bonemap.auto_map(others + controls)
        self.assertEqual(preset, "RIGIFY")
        self.assertEqual(mapping, bonemap.PRESETS["RIGIFY"].bones)  # Spine2 not filled in by the heuristics
        # The metarig itself (it has shoulder.L/.R too) keeps its own preset.
        _, preset = bonemap.auto_map(list(bonemap.PRESETS["RIGIFY_METARIG"].bones.values()) + ["spine.004", "thigh.L"])
        self.assertEqual(preset, "RIGIFY_METARIG")

    def test_rigify_fk_switches(self):
        holders = ["upper_arm_parent.L", "upper_arm_parent.R", "thigh_parent.L"]
        got = bonemap.rigify_fk_switches(["torso", "upper_arm_fk.R", "forearm_fk.R", "hand_fk.L"], holders)
        self.assertEqual(got, ["upper_arm_parent.R"])  # only limbs whose upper FK control is baked
        self.assertEqual(bonemap.rigify_fk_switches(["upper_arm_fk.L", "thigh_fk.L"], holders),
                         ["thigh_parent.L", "upper_arm_parent.L"])
        self.assertEqual(bonemap.rigify_fk_switches(["upper_arm.L"], holders), [])

    def test_evaluation_stages(self):
        # 0 root > 1 spine(keyed) > 2 MCH(copies 0) > 3 arm(keyed) > 4 forearm(keyed) > 5 MCH(copies 1) > 6 hand(keyed)
        # 1 > 7 plain > 8 shoulder(keyed)
        parents = [-1, 0, 1, 2, 3, 4, 5, 1, 7]
        plain = [True, True, False, True, True, False, True, True, True]
        deps = [[], [], [0], [], [], [1], [], [], []]
        stages = retarget.evaluation_stages(parents, plain, deps, [1, 3, 4, 6, 8])
        self.assertEqual(stages, {1: 0, 3: 1, 4: 0, 6: 2, 8: 0})
        # A constraint reading a keyed bone of a later stage delays the reader (and all below it).
        plain[7], deps[7], deps[2] = False, [0], [8]
        stages = retarget.evaluation_stages(parents, plain, deps, [1, 3, 4, 6, 8])
        self.assertEqual(stages, {1: 0, 3: 2, 4: 0, 6: 3, 8: 1})
        deps[2] = [6]  # a cycle through constraints: some order, no endless recursion
        self.assertEqual(set(retarget.evaluation_stages(parents, plain, deps, [1, 3, 6])), {1, 3, 6})
        plain = [True] * 9
        self.assertEqual(set(retarget.evaluation_stages(parents, plain, [[]] * 9, [1, 3, 6]).values()), {0})

    def test_unknown_names_map_nothing(self):
        mapping, preset = bonemap.auto_map(["Bone", "Bone.001", "Bone.002"])
        self.assertEqual(mapping, {})
        self.assertEqual(preset, "")


def synthetic_source(frames=40):
    """Hips > Spine > Chest > {RightArm > RightHand, LeftArm > LeftHand}: random rest offsets (in Blender's
    world frame, facing -Y: right is -X) and smooth random motion; rest world rotations = identity as in BVH."""
    names = ["Hips", "Spine", "Chest", "RightArm", "RightHand", "LeftArm", "LeftHand"]
    parents = [-1, 0, 1, 2, 3, 2, 5]
    offsets = np.array([[0, 0, 0], [0.0, 0.02, 0.2], [0.0, 0.0, 0.25], [-0.15, 0.0, 0.1], [-0.3, 0.05, 0.0],
                        [0.16, 0.0, 0.1], [0.28, -0.04, 0.02]])
    count = len(names)
    rest = np.zeros((count, 3))
    for j in range(1, count):
        rest[j] = rest[parents[j]] + offsets[j]
    skel = retarget.SourceSkeleton(names, parents, rest, np.tile(quat.IDENTITY, (count, 1)))
    t = np.linspace(0, 1, frames)
    local = []
    for j in range(count):
        axis = RNG.normal(size=3)
        angle = 0.8 * np.sin(2 * np.pi * (t * (j + 1) * 0.7 + RNG.uniform()))
        local.append(quat.from_axis_angle(np.tile(axis, (frames, 1)), angle))
    world = [local[0]]
    for j in range(1, count):
        world.append(quat.multiply(world[parents[j]], local[j]))
    world = np.stack(world, axis=1)
    positions = np.zeros((frames, count, 3))
    for j in range(1, count):
        positions[:, j] = positions[:, parents[j]] + quat.rotate(world[:, parents[j]], offsets[j])
    return retarget.SourceMotion(skel, 30.0, world, positions[:, 0]), positions


def build_armature(bones, name="Target"):
    """bones: list of (name, parent or None, head, tail, roll). Returns the object."""
    return armatures.from_bones(name, bones)


class RetargetAgainstBlender(unittest.TestCase):
    def setUp(self):
        bpy.ops.wm.read_factory_settings(use_empty=True)

    def test_world_deltas_reproduced_by_blender_pose(self):
        from coverbal.blender import bake
        motion, positions = synthetic_source()
        o = motion.skeleton.rest_positions
        # Same rest shape as the source but arbitrary bone rolls, an unmapped twist bone splitting each arm and
        # an unmapped spine bone, inside an object turned 70 degrees about Z, scaled and moved.
        bones = [("pelvis", None, o[0] + [0, 0, -0.1], o[0], 0.3),
                 ("spine_a", "pelvis", o[0], o[0] + 0.5 * (o[2] - o[0]), 1.1),
                 ("spine_b", "spine_a", o[0] + 0.5 * (o[2] - o[0]), o[2], -0.7),
                 ("chest", "spine_b", o[2], o[2] + [0, 0.05, 0.1], 2.0)]
        for side, arm, hand in (("R", 3, 4), ("L", 5, 6)):
            mid = o[arm] + 0.5 * (o[hand] - o[arm])
            bones += [("arm." + side, "chest", o[arm], mid, 0.4), ("twist." + side, "arm." + side, mid, o[hand], -1.3),
                      ("hand." + side, "twist." + side, o[hand], o[hand] + [0.0, 0.0, -0.1], 0.9)]
        obj = build_armature(bones)
        yaw = math.radians(70.0)
        obj.rotation_euler = Euler((0.0, 0.0, yaw))
        obj.scale = (0.5, 0.5, 0.5)
        obj.location = (1.0, 2.0, 3.0)
        bpy.context.view_layer.update()
        bone_map = {"Hips": "pelvis", "Spine": "spine_a", "Chest": "chest", "RightArm": "arm.R",
                    "RightHand": "hand.R", "LeftArm": "arm.L", "LeftHand": "hand.L"}
        result = retarget.retarget(motion, bake.target_skeleton(obj), bone_map,
                                   retarget.RetargetOptions(face_forward=False))
        self.assertEqual(set(result.bone_names), set(bone_map.values()))
        bake.write_action(obj, result, 1, "synthetic", "test:synthetic")
        scene = bpy.context.scene
        obj_rot = obj.matrix_world.to_quaternion()
        facing = quat.from_axis_angle([0, 0, 1], yaw)  # the character's front relative to the source's
        src = motion.skeleton
        worst_angle, worst_cos = 0.0, 1.0
        for f in range(motion.frames):
            scene.frame_set(1 + f)
            for name, bname in bone_map.items():
                j = src.index(name)
                pb = obj.pose.bones[bname]
                world = obj_rot @ pb.matrix.to_quaternion()
                rest_world = obj_rot @ obj.data.bones[bname].matrix_local.to_quaternion()
                delta = np.array(world @ rest_world.inverted())
                expected = quat.multiply(quat.multiply(facing, motion.world_rotations[f, j]), quat.conjugate(facing))
                # Where both rest directions coincide (root, branching chest, arm -> hand, leaf hands) the rest
                # alignment is the identity and the world deltas must equal the source's, turned with the
                # character. spine_a starts at the pelvis, the source Spine above it: a real alignment.
                if bname != "spine_a":
                    worst_angle = max(worst_angle, quat.angle_between(delta, expected))
            # World direction of each arm bone, head -> tail, follows the source's arm -> hand (turned).
            for side, arm, hand in (("R", 3, 4), ("L", 5, 6)):
                pb = obj.pose.bones["arm." + side]
                d = np.array(obj_rot @ (pb.tail - pb.head))
                s = quat.rotate(facing, positions[f, hand] - positions[f, arm])
                worst_cos = min(worst_cos, np.dot(d, s) / (np.linalg.norm(d) * np.linalg.norm(s)))
        self.assertLess(worst_angle, 1e-5)
        # 1e-9 held up to 4.5; Blender 5.0 and 5.3 give 1 - 6.6e-8 (0.02 degrees) on the same bake.
        self.assertGreater(worst_cos, 1 - 1e-6)

    def test_constrained_parents_evaluated(self):
        """Mapped bones under unmapped constrained bones (as Rigify's FK controls under MCH bones): the bake
        evaluates the rig for their parents, so Blender's pose still reproduces the source's world deltas."""
        from coverbal.blender import bake, rigify
        motion, _ = synthetic_source(30)
        o = motion.skeleton.rest_positions
        bones = [("pelvis", None, o[0] + [0, 0, -0.1], o[0], 0.3),
                 ("chest", "pelvis", o[2], o[2] + [0, 0, 0.1], -0.4),  # rest directions as the source's: A = 1
                 ("mch_arm", "chest", o[3], o[3] + [0, 0.1, 0], 1.0),
                 ("arm", "mch_arm", o[3], o[4], 0.4),
                 ("mch_hand", "arm", o[4], o[4] + [0, 0, 0.05], -0.2),
                 ("hand", "mch_hand", o[4], o[4] + [-0.1, 0.0, 0.0], 0.9)]
        obj = build_armature(bones)
        c = obj.pose.bones["mch_arm"].constraints.new('COPY_ROTATION')  # half world-fixed, like FK_limb_follow
        c.target, c.subtarget, c.influence = obj, "pelvis", 0.5
        c = obj.pose.bones["mch_hand"].constraints.new('COPY_ROTATION')
        c.target, c.subtarget, c.influence = obj, "chest", 0.3
        bone_map = {"Hips": "pelvis", "Chest": "chest", "RightArm": "arm", "RightHand": "hand"}
        parents, plain, deps = rigify.rig_dependencies(obj)
        names = [b.name for b in obj.data.bones]
        stages = retarget.evaluation_stages(parents, plain, deps, [names.index(b) for b in bone_map.values()])
        self.assertEqual({names[b]: s for b, s in stages.items()}, {"pelvis": 0, "chest": 0, "arm": 1, "hand": 2})
        result = retarget.retarget(motion, bake.target_skeleton(obj), bone_map,
                                   retarget.RetargetOptions(face_forward=False))
        bake.write_action(obj, result, 1, "constrained", "test:constrained")
        scene = bpy.context.scene
        src = motion.skeleton
        worst = 0.0
        for f in range(motion.frames):
            scene.frame_set(1 + f)
            for name, bname in bone_map.items():
                pb = obj.pose.bones[bname]
                delta = np.array(pb.matrix.to_quaternion() @ obj.data.bones[bname].matrix_local.to_quaternion().inverted())
                err = quat.angle_between(delta, motion.world_rotations[f, src.index(name)])
                worst = max(worst, err)
        self.assertLess(worst, 1e-4)

    def test_unmapped_bones_get_no_keys(self):
        from coverbal.blender import bake, compat
        motion, _ = synthetic_source(5)
        o = motion.skeleton.rest_positions
        obj = build_armature([("root", None, o[0], o[0] + [0, 0, 0.1], 0.0),
                              ("arm", "root", o[3], o[4], 0.0), ("extra", "root", o[0], o[0] + [0.1, 0, 0], 0.0)])
        result = retarget.retarget(motion, bake.target_skeleton(obj), {"Hips": "root", "RightArm": "arm"})
        action = bake.write_action(obj, result, 1, "m", "test:m")
        paths = {fc.data_path for fc in compat.action_fcurves(action)}
        self.assertEqual(paths, {'pose.bones["root"].rotation_quaternion', 'pose.bones["arm"].rotation_quaternion'})

    def test_hips_with_hanging_legs_are_left_unrotated_and_the_mapped_bones_still_reach_their_pose(self):
        from coverbal.blender import bake
        motion, _ = synthetic_source(20)
        o = motion.skeleton.rest_positions
        legs = [("thigh.L", "root", o[0] + [0.1, 0, 0], o[0] + [0.1, 0, -0.45], 0.0),
                ("shin.L", "thigh.L", o[0] + [0.1, 0, -0.45], o[0] + [0.1, 0, -0.9], 0.0),
                ("thigh.R", "root", o[0] + [-0.1, 0, 0], o[0] + [-0.1, 0, -0.45], 0.0)]
        upper = [("root", None, o[0], o[0] + [0, 0, 0.1], 0.0), ("spine", "root", o[1], o[2], 0.3),
                 ("chest", "spine", o[2], o[2] + [0, 0, 0.1], 0.0), ("arm", "chest", o[3], o[4], 0.0)]
        bone_map = {"Hips": "root", "Spine": "spine", "Chest": "chest", "RightArm": "arm"}
        rig = bake.target_skeleton(build_armature(upper + legs, "WithLegs"))
        planted = retarget.retarget(motion, rig, bone_map)
        swinging = retarget.retarget(motion, rig, bone_map, retarget.RetargetOptions(plant_legs=False))
        self.assertNotIn("root", planted.bone_names)
        self.assertIn("root", swinging.bone_names)
        self.assertTrue(any("thigh.L" in n and "thigh.R" in n for n in planted.notes), planted.notes)
        # every other mapped bone reaches the same armature-space pose either way: the spine carries the lean
        for name in ("spine", "chest", "arm"):
            a = planted.pose_rotations[:, planted.bone_names.index(name)]
            b = swinging.pose_rotations[:, swinging.bone_names.index(name)]
            np.testing.assert_allclose(np.abs(np.sum(a * b, axis=1)), 1.0, atol=1e-9)
        # a short tail bone under the hips is not a leg; nor is a limb holding a mapped bone
        tail = [("tail", "root", o[0], o[0] + [0, 0.1, -0.05], 0.0)]
        rig = bake.target_skeleton(build_armature(upper + tail, "WithTail"))
        self.assertIn("root", retarget.retarget(motion, rig, bone_map).bone_names)
        self.assertEqual(retarget.hanging_limbs(rig, {rig.names.index("arm")}, rig.names.index("root")), [])

    def test_bad_maps_raise_retarget_error(self):
        from coverbal.blender import bake
        motion, _ = synthetic_source(3)
        obj = build_armature([("root", None, (0, 0, 0), (0, 0, 1), 0.0)])
        target = bake.target_skeleton(obj)
        with self.assertRaises(retarget.RetargetError) as ctx:
            retarget.retarget(motion, target, {"Hips": "missing_bone", "Nope": "root"})
        self.assertIn("missing_bone", str(ctx.exception))
        result = retarget.retarget(motion, target, {"Hips": "root", "RightArm": "missing_bone"})
        self.assertEqual(result.bone_names, ["root"])
        self.assertTrue(any("missing_bone" in w for w in result.warnings))


class StripTiming(unittest.TestCase):
    def setUp(self):
        bpy.ops.wm.read_factory_settings(use_empty=True)

    def test_maths(self):
        t = timing.strip_timing(frame_start=10, frame_offset_start=24, frame_offset_end=12, frame_duration=240,
                                fps=24, fps_base=1.001)
        self.assertEqual((t.frame_final_start, t.frame_final_end, t.frame_count), (34, 238, 204))
        a0, a1 = t.audible_seconds()
        self.assertAlmostEqual(a0, 24 * 1.001 / 24)
        self.assertAlmostEqual(a1, 228 * 1.001 / 24)
        self.assertEqual(t.sample_range(16000), (int(a0 * 16000 + 1e-9), int(a1 * 16000 + 1e-9)))
        np.testing.assert_allclose(t.audio_time(t.key_frames())[:2], [a0, a0 + 1.001 / 24])
        self.assertEqual(timing.motion_frame_count(10.0, 30.0), 301)
        with self.assertRaises(ValueError):
            timing.scene_fps(0, 1)

    def test_real_strip_fields(self):
        wav = support.shared("zeggs/001_Neutral_0.wav")
        if wav is None:
            self.skipTest("shared data absent: zeggs/001_Neutral_0.wav")
        from coverbal.blender import compat
        for fps, base in ((24, 1.001), (30, 1.0), (60, 1.0)):
            scene = bpy.context.scene
            scene.render.fps, scene.render.fps_base = fps, base
            strip = support.new_sound_strip(scene, "speech%d" % fps, wav, channel=1, frame_start=7)
            strip.frame_offset_start = 30
            strip.frame_offset_end = 15
            strip.frame_start = 20  # the artist moves the strip
            rate = fps / base
            length = 7286 / 60.0  # seconds of the take
            t = timing.StripTiming(strip.frame_start, strip.frame_final_start, strip.frame_final_end, rate)
            self.assertEqual(t.frame_final_start, 50)
            # Blender sizes the strip from the sound length at the scene rate.
            self.assertLessEqual(abs(strip.frame_duration - length * rate), 1.0)
            a0, a1 = t.audible_seconds()
            self.assertAlmostEqual(a0, 30 / rate)
            self.assertAlmostEqual(a1, (strip.frame_duration - 15) / rate)
            ref = timing.strip_timing(strip.frame_start, strip.frame_offset_start, strip.frame_offset_end,
                                      strip.frame_duration, fps, base)
            self.assertEqual((ref.frame_final_start, ref.frame_final_end), (t.frame_final_start, t.frame_final_end))


if __name__ == "__main__":
    support.run([Quaternions, BoneMaps, RetargetAgainstBlender, StripTiming])

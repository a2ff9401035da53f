# SPDX-License-Identifier: GPL-3.0-or-later
"""Baking a ZEGGS take (first 10 s) onto real characters through the Bake BVH Motion operator.

* Training skeleton (an armature built from the BVH rest pose, different bone rolls): joint positions
  relative to the hips must equal the native forward kinematics within a millimetre.
* GENEA avatar, a Rigify metarig and the rig Rigify generates from it (other names, proportions, T/A rest
  poses, twist bones, Euler shoulders; FK controls under constrained MCH bones and an IK/FK switch): the
  character's wrist rises when the speaker's wrist rises (Pearson r of wrist-height tracks > 0.9 for both
  hands; > 0.99 for the generated rig's deforming hands), and the hands stay on their own side.
Blender evaluates the poses (scene.frame_set), so the whole chain bake -> F-curves -> pose is checked.
"""
import os
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import armatures  # noqa: E402
import blender_test_support as support  # noqa: E402

import addon_utils  # noqa: E402
import bpy  # noqa: E402
import numpy as np  # noqa: E402

import coverbal  # noqa: E402
from coverbal.blender import compat  # noqa: E402
from coverbal.core import native, retarget  # noqa: E402

BVH = "zeggs/001_Neutral_0.bvh"
SECONDS = 10.0
FPS = 30


def setUpModule():
    coverbal.register()


def tearDownModule():
    coverbal.unregister()


def source_positions(path):
    """Native FK of the take resampled to FPS, first SECONDS: ([F][J][3] Blender world metres, names)."""
    cb = native.load()
    motion = cb.resample(cb.read_bvh(path), float(FPS))
    frames = int(SECONDS * FPS) + 1
    p = np.asarray(cb.world_positions(motion))[:frames]
    return retarget.bvh_to_blender_positions(p), list(motion.joint_names)


def bake(obj, path, **kw):
    # Set here, after any import: the FBX importer sets the scene rate from the file (23.976 for GENEA).
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = FPS, 1.0
    bpy.context.view_layer.objects.active = obj
    result = bpy.ops.coverbal.bake_bvh(filepath=path, max_seconds=SECONDS, frame_start=1, **kw)
    assert result == {'FINISHED'}, result
    frames = int(SECONDS * FPS) + 1
    assert tuple(obj.animation_data.action.frame_range) == (1.0, float(frames)), obj.animation_data.action.frame_range


def bone_tracks(obj, bones, frames):
    """World head positions [F][len(bones)][3] as Blender evaluates them, frames 1..frames. A name ending in
    ':tail' gives that bone's tail."""
    scene = bpy.context.scene
    out = np.zeros((frames, len(bones), 3))
    mw = obj.matrix_world
    for f in range(frames):
        scene.frame_set(1 + f)
        for k, b in enumerate(bones):
            name, _, end = b.partition(":")
            pb = obj.pose.bones[name]
            out[f, k] = tuple(mw @ (pb.tail if end == "tail" else pb.head))
    return out


def shoulder_heights(points):
    """points [F][3][3]: neck base, right and left upper-arm joints. Returns [F][2]: the height of each
    upper arm above the neck base over the distance between the upper arms (scale-free; a shrug raises it)."""
    width = np.linalg.norm(points[:, 2] - points[:, 1], axis=1)
    return (points[:, 1:, 2] - points[:, :1, 2]) / width[:, None]


def bend_angles(points):
    """points [F][3][3]: elbow, wrist, hand tip. Returns [F] the wrist bend in degrees (0 = straight)."""
    a = points[:, 1] - points[:, 0]
    b = points[:, 2] - points[:, 1]
    cos = np.sum(a * b, axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


class Characters(unittest.TestCase):
    def setUp(self):
        self.path = support.shared(BVH)
        if self.path is None:
            self.skipTest("shared data absent: " + BVH)
        bpy.ops.wm.read_factory_settings(use_empty=True)
        self.src, self.names = source_positions(self.path)
        cb = native.load()
        motion = cb.read_bvh(self.path)
        self.src_rest = retarget.source_skeleton_from_bvh(motion.joint_names, motion.parents,
                                                          np.asarray(motion.offsets)).rest_positions
        assert list(motion.joint_names) == self.names

    def check_wrists(self, obj, right, left, min_r=0.9):
        frames = self.src.shape[0]
        tracks = bone_tracks(obj, [right, left], frames)
        for k, joint in enumerate(("RightHand", "LeftHand")):
            src_z = self.src[:, self.names.index(joint), 2]
            tgt_z = tracks[:, k, 2]
            self.assertGreater(np.std(src_z), 0.01, "the take must move the %s" % joint)
            r = np.corrcoef(src_z, tgt_z)[0, 1]
            print("%s %s: wrist-height Pearson r = %.4f" % (obj.name, joint, r))
            self.assertGreater(r, min_r, "%s wrist height does not follow the speaker's (r=%.3f)" % (joint, r))
        # Right hand on the character's right (-X when facing -Y), left on its left, every frame.
        self.assertTrue(np.all(tracks[:, 0, 0] < tracks[:, 1, 0]))
        return tracks

    def check_shoulders(self, obj, neck, right_arm, left_arm, tolerance=0.03, absolute_tolerance=None):
        """No shrug: per frame, each upper arm's height above the neck base over the shoulder width
        (shoulder_heights; Spine3_end is the training skeleton's neck base) moves away from its rest value
        as the speaker's does, within `tolerance`; with absolute_tolerance the values themselves must match
        too (the rest values differ with the character's proportions: the metarig's neck sits lower)."""
        joints = [self.names.index(n) for n in ("Spine3_end", "RightArm", "LeftArm")]
        src = shoulder_heights(self.src[:, joints])
        src_rest = shoulder_heights(self.src_rest[None, joints])[0]
        bones = [neck, right_arm, left_arm]
        tgt = shoulder_heights(bone_tracks(obj, bones, self.src.shape[0]))
        mw = obj.matrix_world
        tgt_rest = shoulder_heights(np.array([[tuple(mw @ obj.data.bones[b].head_local) for b in bones]]))[0]
        err = np.abs(tgt - src)
        change_err = np.abs((tgt - tgt_rest) - (src - src_rest))
        for k, side in enumerate(("right", "left")):
            print("%s %s shoulder height/width: speaker mean %.3f (rest %.3f), character mean %.3f (rest %.3f), "
                  "max |diff| %.3f, max |diff of change from rest| %.3f"
                  % (obj.name, side, src[:, k].mean(), src_rest[k], tgt[:, k].mean(), tgt_rest[k],
                     err[:, k].max(), change_err[:, k].max()))
        self.assertLess(change_err.max(), tolerance, "the character's shoulders do not move like the speaker's")
        if absolute_tolerance is not None:
            self.assertLess(err.max(), absolute_tolerance, "the character's shoulders do not sit like the speaker's")

    def check_wrist_bends(self, obj, right, left, tolerance=15.0):
        """Hands in line with the forearms as the speaker's are: per frame the wrist bend (forearm -> hand
        direction) matches within `tolerance` degrees. right/left: (elbow, wrist, hand tip) point names."""
        for side, points in (("Right", right), ("Left", left)):
            joints = ["%sForeArm" % side, "%sHand" % side, "%sHand_end" % side]
            src = bend_angles(self.src[:, [self.names.index(n) for n in joints]])
            tgt = bend_angles(bone_tracks(obj, list(points), self.src.shape[0]))
            err = np.abs(tgt - src)
            print("%s %s wrist bend: speaker mean %.1f deg, character mean %.1f deg, max |diff| %.1f deg"
                  % (obj.name, side, src.mean(), tgt.mean(), err.max()))
            self.assertLess(err.max(), tolerance, "the %s hand bends away from the forearm" % side.lower())

    def build_training_skeleton(self, legs=False):
        """An armature from the BVH rest pose (different bone rolls): (object, motion). The shared takes are upper
        body only; legs=True adds a full-body character's legs under Hips (thigh, shin, foot, toe, ZEGGS names)."""
        cb = native.load()
        motion = cb.read_bvh(self.path)
        rest = retarget.source_skeleton_from_bvh(motion.joint_names, motion.parents, np.asarray(motion.offsets))
        bones = armatures.skeleton_bones(motion.joint_names, motion.parents, rest.rest_positions, skip=motion.end_site,
                                         leaf_tail=(0, 0, 0.05), roll=lambda j: 0.37 * j)  # rolls unlike the BVH's
        obj = armatures.from_bones("Training", bones)
        data = obj.data
        bpy.ops.object.mode_set(mode='EDIT')
        if legs:
            hips = data.edit_bones["Hips"]
            x0, y0, z0 = hips.head
            # leg length: the hips' height on a person is about 1.5 times the hips-to-neck span
            h = 1.5 * (max(b.head[2] for b in data.edit_bones) - z0)
            for side, dx in (("Left", 0.09 * h), ("Right", -0.09 * h)):
                x = x0 + dx
                points = [(x, y0, z0 - 0.05 * h), (x, y0, z0 - 0.5 * h), (x, y0 + 0.02 * h, z0 - 0.92 * h),
                          (x, y0 - 0.12 * h, z0 - 0.98 * h), (x, y0 - 0.2 * h, z0 - 0.98 * h)]
                parent = hips
                for k, name in enumerate(("UpLeg", "Leg", "Foot", "ToeBase")):
                    eb = data.edit_bones.new(side + name)
                    eb.head, eb.tail = points[k], points[k + 1]
                    eb.parent = parent
                    eb.use_connect = k > 0
                    parent = eb
        bpy.ops.object.mode_set(mode='OBJECT')
        return obj, motion

    def check_feet_planted(self, obj, bones, what):
        """Toe and foot heights within 1 cm of rest and no slide over 2 cm across the bake (in fact: still)."""
        tracks = bone_tracks(obj, bones, self.src.shape[0])
        mw = obj.matrix_world
        rest = np.array([tuple(mw @ obj.data.bones[b.partition(":")[0]].head_local) for b in bones])
        rest[[k for k, b in enumerate(bones) if b.endswith(":tail")]] = [
            tuple(mw @ obj.data.bones[b.partition(":")[0]].tail_local) for b in bones if b.endswith(":tail")]
        height = np.abs(tracks[:, :, 2] - rest[None, :, 2]).max()
        slide = np.linalg.norm(tracks[:, :, :2] - tracks[:1, :, :2], axis=2).max()
        print("%s: feet height off rest by at most %.2e m, slide %.2e m" % (what, height, slide))
        self.assertLess(height, 0.01)
        self.assertLess(slide, 0.02)
        return height, slide

    def test_training_skeleton_reproduces_forward_kinematics(self):
        obj, motion = self.build_training_skeleton()
        names = motion.joint_names
        bake(obj, self.path, face_forward=False, plant_legs=False)
        self.assertEqual(obj.coverbal.detected_preset, "TRAINING")
        joints = [n for j, n in enumerate(names) if not motion.end_site[j]]
        tracks = bone_tracks(obj, joints, self.src.shape[0])
        src = self.src[:, [names.index(n) for n in joints]]
        hips = joints.index("Hips")
        err = np.linalg.norm((tracks - tracks[:, hips:hips + 1]) - (src - src[:, hips:hips + 1]), axis=2)
        print("training skeleton: max joint error relative to hips %.2e m" % err.max())
        self.assertLess(err.max(), 1e-3)

    def test_training_skeleton_keeps_its_feet_planted_by_default(self):
        """The ZEGGS-style character: its legs hang from Hips, which the bone map maps. By default the hips are
        left unrotated, so the toes stay where they are, and the hands still follow the speaker's."""
        obj, motion = self.build_training_skeleton(legs=True)
        feet = ["LeftFoot", "RightFoot", "LeftToeBase", "RightToeBase:tail"]
        self.assertTrue(all(b.partition(":")[0] in obj.data.bones for b in feet))
        bake(obj, self.path)
        paths = {fc.data_path for fc in compat.action_fcurves(obj.animation_data.action)}
        self.assertFalse(any('"Hips"' in p for p in paths), "the hips were keyed")
        self.check_wrists(obj, "RightHand", "LeftHand", min_r=0.95)
        height, slide = self.check_feet_planted(obj, feet, "training skeleton")
        self.assertLess(max(height, slide), 1e-4)
        # Without it the speaker's pelvis swings the legs: what the option is for.
        obj.animation_data.action = None
        bake(obj, self.path, plant_legs=False)
        tracks = bone_tracks(obj, feet, self.src.shape[0])
        swing = np.linalg.norm(tracks - tracks[:1], axis=2).max()
        print("training skeleton, hips rotated: feet move by up to %.3f m" % swing)
        self.assertGreater(swing, 0.01)

    def test_genea_avatar(self):
        fbx = support.shared("rigs/genea_avatar.fbx")
        if fbx is None:
            self.skipTest("shared data absent: rigs/genea_avatar.fbx")
        bpy.ops.import_scene.fbx(filepath=fbx)
        for o in [o for o in bpy.data.objects if o.type == 'MESH']:
            bpy.data.objects.remove(o)  # skinning is irrelevant here and makes frame_set slow
        obj = next(o for o in bpy.data.objects if o.type == 'ARMATURE')
        bake(obj, self.path)
        self.assertEqual(obj.coverbal.detected_preset, "GENEA")
        self.check_wrists(obj, "b_r_wrist", "b_l_wrist")
        self.check_shoulders(obj, "b_neck0", "b_r_arm", "b_l_arm", absolute_tolerance=0.06)
        # The hand's tail points up like every tail of this FBX; its direction is towards the middle finger.
        self.check_wrist_bends(obj, ("b_r_forearm", "b_r_wrist", "b_r_middle1"),
                               ("b_l_forearm", "b_l_wrist", "b_l_middle1"))
        # Twist bones are unmapped: no keys, so the artist's own rig logic stays in charge.
        paths = {fc.data_path for fc in compat.action_fcurves(obj.animation_data.action)}
        self.assertFalse(any("twist" in p for p in paths))
        # The legs stay planted (the takes have no leg motion; b_root is unmapped).
        legs = ["b_root", "b_l_leg", "b_r_leg", "b_l_foot", "b_r_foot"]
        tracks = bone_tracks(obj, legs, self.src.shape[0])
        drift = np.linalg.norm(tracks - tracks[:1], axis=2).max()
        print("GENEA legs: max knee/foot displacement %.2e m" % drift)
        self.assertLess(drift, 1e-4)

    def test_rigify_metarig(self):
        addon_utils.enable("rigify", default_set=True)
        try:
            bpy.ops.object.armature_human_metarig_add()
            obj = bpy.context.object
            self.assertEqual(obj.pose.bones["shoulder.R"].rotation_mode, 'YXZ')
            bake(obj, self.path)
            self.assertEqual(obj.coverbal.detected_preset, "RIGIFY_METARIG")
            self.check_wrists(obj, "hand.R", "hand.L")
            self.check_shoulders(obj, "spine.004", "upper_arm.R", "upper_arm.L")
            self.check_wrist_bends(obj, ("forearm.R", "hand.R", "hand.R:tail"), ("forearm.L", "hand.L", "hand.L:tail"))
            paths = {fc.data_path for fc in compat.action_fcurves(obj.animation_data.action)}
            self.assertIn('pose.bones["shoulder.R"].rotation_euler', paths)  # keyed in the bone's own mode
            # The metarig's thighs hang from "spine" (its hips): the feet stay planted.
            self.check_feet_planted(obj, ["foot.L", "foot.R", "toe.L:tail", "toe.R:tail"], "Rigify metarig")
        finally:
            addon_utils.disable("rigify", default_set=True)

    def test_rigify_generated_rig(self):
        """The rig Rigify generates from the human metarig: FK controls under constrained MCH bones, arms
        switched to FK by keys in our action; the deforming hands (DEF-hand) must follow the speaker."""
        addon_utils.enable("rigify", default_set=True)
        try:
            bpy.ops.object.armature_human_metarig_add()
            metarig = bpy.context.object
            bpy.ops.object.mode_set(mode='EDIT')  # no face: generating and evaluating it only costs time
            face = metarig.data.edit_bones["face"]
            for eb in [face] + list(face.children_recursive):
                metarig.data.edit_bones.remove(eb)
            bpy.ops.object.mode_set(mode='OBJECT')
            self.assertEqual(bpy.ops.pose.rigify_generate(), {'FINISHED'})
            obj = bpy.context.object
            self.assertIsNot(obj, metarig)
            bpy.data.objects.remove(metarig)
            switches = [obj.pose.bones["upper_arm_parent." + s] for s in "LR"]
            self.assertEqual([pb["IK_FK"] for pb in switches], [0.0, 0.0])  # Rigify's default: IK
            # The artist's own action (it keys the left switch) must survive, stashed and unchanged.
            switches[0]["IK_FK"] = 0.25
            switches[0].keyframe_insert('["IK_FK"]', frame=1)
            user_action = obj.animation_data.action
            bake(obj, self.path)
            self.assertEqual(obj.coverbal.detected_preset, "RIGIFY")
            mapping = {item.source: item.target for item in obj.coverbal.bone_map}
            self.assertEqual(mapping["LeftHand"], "hand_fk.L")
            self.assertEqual(mapping["Spine2"], "")  # left to the two FK spine controls on purpose
            self.check_wrists(obj, "DEF-hand.R", "DEF-hand.L", min_r=0.99)
            self.check_shoulders(obj, "DEF-spine.004", "DEF-upper_arm.R", "DEF-upper_arm.L")
            self.check_wrist_bends(obj, ("DEF-forearm.R", "DEF-hand.R", "DEF-hand.R:tail"),
                                   ("DEF-forearm.L", "DEF-hand.L", "DEF-hand.L:tail"))
            # FK while our action plays, keyed in it; the artist's action is stashed with its own key.
            curves = {fc.data_path: fc for fc in compat.action_fcurves(obj.animation_data.action)}
            for side in "LR":
                fc = curves['pose.bones["upper_arm_parent.%s"]["IK_FK"]' % side]
                self.assertEqual(fc.evaluate(1.0), 1.0)
            self.assertIsNot(obj.animation_data.action, user_action)
            self.assertTrue(any(s.action == user_action for t in obj.animation_data.nla_tracks for s in t.strips))
            self.assertEqual([fc.evaluate(1.0) for fc in compat.action_fcurves(user_action)], [0.25])
            self.assertIn('pose.bones["upper_arm_fk.L"].rotation_quaternion', curves)
            self.assertFalse([p for p in curves if "MCH-" in p or "ORG-" in p or "DEF-" in p])
        finally:
            addon_utils.disable("rigify", default_set=True)


if __name__ == "__main__":
    support.run([Characters])

# SPDX-License-Identifier: GPL-3.0-or-later
"""The artist's whole path on the package built by scripts/build_addon.sh, installed as this Blender installs
it (an extension on 4.2+, a legacy add-on on 3.x: test_addon_install.install_zip), with the native module and
libraries from the zip only (the source tree and COVERBAL_MODULE_DIR are out of reach):

speech (assets/speech/jfk.flac, 11 s) on a rig generated here with names of another convention (Unreal-style
pelvis / spine_01 / upperarm_r / hand_r, bones not along the training skeleton's offsets), Bake Gestures moves
the wrists, the gesture track edited by hand and Resynthesize, the NLA result mode, undo of a bake, and Bake All
with two characters on two strips. The short list every Blender of the matrix runs (blender_tests/bpy_matrix.py).
"""
import os
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import armatures  # noqa: E402
import blender_test_support as support  # noqa: E402

import addon_utils  # noqa: E402
import bpy  # noqa: E402
import numpy as np  # noqa: E402

import test_addon_install as install  # noqa: E402

CLIP = os.path.join(support.ROOT, "assets", "speech", "jfk.flac")
# An Unreal-style biped (name, parent, head, tail) in metres, Z up, facing -Y; arms hang down at 30 degrees.
RIG = [
    ("root", None, (0, 0, 0), (0, 0, 0.1)),
    ("pelvis", "root", (0, 0, 0.95), (0, 0, 1.05)),
    ("spine_01", "pelvis", (0, 0, 1.05), (0, 0, 1.18)),
    ("spine_02", "spine_01", (0, 0, 1.18), (0, 0, 1.30)),
    ("spine_03", "spine_02", (0, 0, 1.30), (0, 0, 1.42)),
    ("neck_01", "spine_03", (0, 0, 1.42), (0, 0, 1.52)),
    ("head", "neck_01", (0, 0, 1.52), (0, 0, 1.72)),
    ("clavicle_r", "spine_03", (-0.03, 0, 1.40), (-0.17, 0, 1.40)),
    ("upperarm_r", "clavicle_r", (-0.17, 0, 1.40), (-0.30, 0, 1.17)),
    ("lowerarm_r", "upperarm_r", (-0.30, 0, 1.17), (-0.42, -0.02, 0.95)),
    ("hand_r", "lowerarm_r", (-0.42, -0.02, 0.95), (-0.46, -0.03, 0.87)),
    ("clavicle_l", "spine_03", (0.03, 0, 1.40), (0.17, 0, 1.40)),
    ("upperarm_l", "clavicle_l", (0.17, 0, 1.40), (0.30, 0, 1.17)),
    ("lowerarm_l", "upperarm_l", (0.30, 0, 1.17), (0.42, -0.02, 0.95)),
    ("hand_l", "lowerarm_l", (0.42, -0.02, 0.95), (0.46, -0.03, 0.87)),
    ("thigh_r", "pelvis", (-0.1, 0, 0.95), (-0.1, 0, 0.5)),
    ("thigh_l", "pelvis", (0.1, 0, 0.95), (0.1, 0, 0.5)),
]


def unseen_rig(name):
    return armatures.from_bones(name, RIG)


class ArtistOnInstalledPackage(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        support.require_audaspace()  # no sound strips without it (PyPI's bpy 4.2)
        cls.tmp = tempfile.TemporaryDirectory(prefix="coverbal_artist_")
        cls.zip = install.build_zip(cls.tmp.name)
        # Only the installed copy may be found: neither the source tree nor the build's module folder.
        cls.saved_path = list(sys.path)
        hidden = {os.path.abspath(p) for p in (support.ADDON_DIR, support.MODULE_DIR)}
        sys.path[:] = [p for p in sys.path if os.path.abspath(p) not in hidden]
        cls.saved_env = os.environ.pop("COVERBAL_MODULE_DIR", None)
        for name in [m for m in sys.modules if m == "coverbal" or m.startswith("coverbal.") or m == "_coverbal"]:
            del sys.modules[name]
        bpy.ops.wm.read_factory_settings(use_empty=True)
        if not install.EXTENSIONS:
            bpy.context.preferences.filepaths.script_directory = os.path.join(cls.tmp.name, "scripts")
            bpy.utils.refresh_script_paths()
        assert install.install_zip(cls.zip) == {'FINISHED'}
        if not install.EXTENSIONS:
            addon_utils.enable(install.MODULE, default_set=True)
        cls.installed = install.installed_dir(os.path.join(cls.tmp.name, "scripts"))

    @classmethod
    def tearDownClass(cls):
        addon_utils.disable(install.MODULE, default_set=True)
        sys.path[:] = cls.saved_path
        if cls.saved_env is not None:
            os.environ["COVERBAL_MODULE_DIR"] = cls.saved_env
        cls.tmp.cleanup()

    def setUp(self):
        self.assertIn(install.MODULE, bpy.context.preferences.addons)
        bpy.ops.wm.read_homefile(use_empty=True)  # keeps the preferences and the enabled add-on
        self.scene = bpy.context.scene
        self.scene.render.fps, self.scene.render.fps_base = 25, 1.0
        self.compat = install.installed_module("blender.compat")
        self.annotations = install.installed_module("blender.annotations")

    def speech(self, name, start, channel=1):
        strip = self.compat.new_sound_strip(self.scene, name, CLIP, channel, start)
        strip.frame_offset_start = 7
        return strip

    def link(self, obj, strip):
        bpy.context.view_layer.objects.active = obj
        self.assertEqual(bpy.ops.coverbal.link_strip(strip=strip.name), {'FINISHED'})
        return self.scene.coverbal.links[self.scene.coverbal.link_index]

    def wrists(self, obj, first, count):
        """[count, 2, 3] world positions of hand_r, hand_l."""
        out = np.empty((count, 2, 3))
        for k in range(count):
            self.scene.frame_set(first + k)
            for j, bone in enumerate(("hand_r", "hand_l")):
                out[k, j] = obj.matrix_world @ obj.pose.bones[bone].head
        return out

    def test_bake_edit_resynthesize_nla_undo(self):
        native = install.installed_module("core.native").load()
        # The Linux zip's module sits in the installed add-on; a Windows or macOS zip's comes from its wheel, which
        # Blender installs into the extensions' own site-packages (.local).
        homes = [self.installed]
        if bpy.app.version >= (4, 2, 0):
            homes.append(bpy.utils.user_resource('EXTENSIONS', path=".local"))
        self.assertTrue(any(os.path.abspath(native.__file__).startswith(os.path.abspath(h)) for h in homes),
                        (native.__file__, homes))
        obj = unseen_rig("Rig")
        strip = self.speech("Speech", 12)
        first, n = int(strip.frame_final_start), int(strip.frame_final_duration)
        link = self.link(obj, strip)
        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        mapped = {i.target for i in obj.coverbal.bone_map if i.target}
        self.assertLessEqual({"pelvis", "upperarm_r", "lowerarm_r", "hand_r", "hand_l"}, mapped)
        action = obj.animation_data.action
        self.assertEqual(action.name, "Rig: Speech")
        curves = {fc.data_path for fc in self.compat.action_fcurves(action)}
        self.assertIn('pose.bones["lowerarm_r"].rotation_quaternion', curves)
        baked = self.wrists(obj, first, n)
        travel = np.linalg.norm(baked - baked[0], axis=2).max(axis=0)
        self.assertGreater(travel.max(), 0.05, "the wrists do not move (m): %s" % travel)

        # The artist replaces the generated track by one span of their own, then resynthesizes. (How many spans
        # the demo model finds in this clip varies between Blender versions: 0 at 25 fps on 4.5, 1 on 3.4, as
        # Blender's audio decoding differs in the last digits; the track itself is there in any case.)
        channel = link.track_channel
        self.assertEqual(self.compat.channel_name(self.scene, channel), "Gestures: Rig")
        for s in self.annotations.channel_spans(self.scene, channel):
            self.compat.top_strips(self.scene).remove(s)
        a = first + n // 3
        self.compat.new_color_strip(self.scene, "mine", channel, a, a + 50)
        self.assertEqual(bpy.ops.coverbal.resynthesize(), {'FINISHED'})
        edited = self.wrists(obj, first, n)
        self.assertGreater(np.abs(edited - baked).max(), 0.01, "Resynthesize left the motion as it was")
        self.assertEqual(obj.animation_data.action.name, "Rig: Speech")

        # NLA result mode: our action on the 'Coverbal' track, the artist's active action left alone.
        mine = bpy.data.actions.new("ArtistPose")
        self.compat.assign_action(obj, mine)
        self.scene.coverbal.bake_mode = 'NLA'
        self.assertEqual(bpy.ops.coverbal.bake_gestures(edited_track='KEEP'), {'FINISHED'})
        self.assertEqual(obj.animation_data.action, mine)
        track = obj.animation_data.nla_tracks["Coverbal"]
        self.assertEqual([s.action.name for s in track.strips], ["Rig: Speech"])

        # Undo of a bake (see test_addon_bake.test_undo_restores_previous_state for the undo-step calls).
        self.scene.coverbal.bake_mode = 'ACTIVE'
        bpy.ops.ed.undo_push(message="before bake")
        bpy.context.view_layer.objects.active = obj
        self.assertEqual(bpy.ops.coverbal.bake_gestures('EXEC_DEFAULT', True, edited_track='KEEP'), {'FINISHED'})
        self.assertEqual(bpy.data.objects["Rig"].animation_data.action.name, "Rig: Speech")
        bpy.ops.ed.undo()
        self.assertEqual(bpy.data.objects["Rig"].animation_data.action.name, "ArtistPose")

    def test_bake_all_two_characters(self):
        a, b = unseen_rig("Ann"), unseen_rig("Bob")
        b.location.x = 1.5
        sa, sb = self.speech("SpeechA", 1, 1), self.speech("SpeechB", 40, 2)
        self.link(a, sa)
        self.link(b, sb)
        self.assertEqual(bpy.ops.coverbal.bake_all(), {'FINISHED'})
        for obj, strip in ((a, sa), (b, sb)):
            action = obj.animation_data.action
            self.assertEqual(action.name, "%s: %s" % (obj.name, strip.name))
            start = int(strip.frame_final_start)  # the audible start, after the trim
            self.assertEqual(action.frame_range[0], start)
            w = self.wrists(obj, start, 60)
            self.assertGreater(np.linalg.norm(w - w[0], axis=2).max(), 0.01, obj.name)
        self.assertNotEqual(a.animation_data.action, b.animation_data.action)


if __name__ == "__main__":
    support.run([ArtistOnInstalledPackage])

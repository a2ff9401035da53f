# SPDX-License-Identifier: GPL-3.0-or-later
"""Train Model from the add-on: a folder of takes -> a model file the links then use; cancel writes nothing;
bad folders are reported."""
import math
import os
import shutil
import struct
import sys
import tempfile
import unittest
import wave

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blender_test_support as support  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import coverbal  # noqa: E402
import test_addon_bake as fixtures  # noqa: E402  (training-skeleton BVH writer and armature)

SECONDS = 6.0


def write_take(folder, name, phase):
    """A BVH on the training skeleton whose right arm rises while a voiced tone plays (2-4 s), and that tone."""
    bvh = os.path.join(folder, name + ".bvh")
    fixtures.BVH_SECONDS = SECONDS
    fixtures.write_bvh(bvh)
    # Raise the right arm (RightArm Z rotation) while "speaking".
    lines = open(bvh).read().splitlines()
    start = lines.index("MOTION") + 3
    header = [l for l in lines[:start]]
    order = [l.split()[1] for l in header if l.strip().startswith(("ROOT", "JOINT"))]
    col = 6 + 3 * (order.index("RightArm") - 1)
    rows = []
    for f, row in enumerate(lines[start:]):
        t = f / fixtures.BVH_FPS
        values = row.split()
        for c in range(6, len(values)):  # every joint sways a little, each at its own rate
            values[c] = "%.4f" % (float(values[c]) + 4.0 * math.sin((0.5 + 0.13 * c) * t + phase + c))
        up = 1.0 / (1.0 + math.exp(-12 * (t - 2.0))) * (1.0 - 1.0 / (1.0 + math.exp(-12 * (t - 4.0))))
        values[col] = "%.4f" % (-100.0 * up + 5 * math.sin(3 * t + phase))
        rows.append(" ".join(values))
    with open(bvh, "w") as fh:
        fh.write("\n".join(header + rows) + "\n")
    wav = os.path.join(folder, name + ".wav")
    rate = 16000
    with wave.open(wav, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        frames = []
        for i in range(int(SECONDS * rate)):
            t = i / rate
            amp = 6000 if 2.0 <= t < 4.0 else 0
            f0 = 140 + 20 * math.sin(2 * math.pi * 0.8 * t)
            v = sum(math.sin(2 * math.pi * h * f0 * t) / h for h in range(1, 6))
            frames.append(struct.pack("<h", int(amp * v / 2)))
        w.writeframes(b"".join(frames))
    return bvh, wav


def setUpModule():
    coverbal.register()


def tearDownModule():
    coverbal.unregister()


class TrainModel(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="coverbal_train_")
        cls.takes = os.path.join(cls.tmp, "takes")
        os.makedirs(cls.takes)
        for i in range(2):
            write_take(cls.takes, "take%d" % i, 0.7 * i)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def setUp(self):
        bpy.ops.wm.read_factory_settings(use_empty=True)

    def test_train_then_bake_with_it(self):
        from coverbal.blender import compat
        out = os.path.join(self.tmp, "studio.cvb")
        obj = fixtures.training_armature()
        self.assertEqual(bpy.context.scene.sequence_editor_create() is not None, True)
        support.new_sound_strip(bpy.context.scene, "Speech", os.path.join(self.takes, "take1.wav"), 1, 1)
        bpy.ops.coverbal.link_strip(strip="Speech")
        result = bpy.ops.coverbal.train_model(directory=self.takes, output=out, latent_dim=3, iterations=30)
        self.assertEqual(result, {'FINISHED'})
        self.assertTrue(os.path.isfile(out))
        link = bpy.context.scene.coverbal.links[0]
        self.assertEqual(link.model_path, out)  # the selected link now uses it
        import _coverbal
        model = _coverbal.load_model(out)
        self.assertTrue(model.has_speech_model)
        self.assertIn("take0.bvh", model.provenance_json)
        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        self.assertEqual(obj.animation_data.action.name, "%s: Speech" % obj.name)

    def test_activity_model_bakes_a_level_track(self):
        from coverbal.blender import annotations, compat
        out = os.path.join(self.tmp, "activity.cvb")
        fixtures.training_armature()
        bpy.context.scene.sequence_editor_create()
        support.new_sound_strip(bpy.context.scene, "Speech", os.path.join(self.takes, "take1.wav"), 1, 1)
        bpy.ops.coverbal.link_strip(strip="Speech")
        result = bpy.ops.coverbal.train_model(directory=self.takes, output=out, latent_dim=3, iterations=30,
                                              annotation='activity')
        self.assertEqual(result, {'FINISHED'})
        import _coverbal
        model = _coverbal.load_model(out)
        self.assertEqual(model.annotation_scheme, "activity")
        self.assertEqual(model.label_names, ["rest", "low activity", "high activity"])
        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        spans = annotations.channel_spans(bpy.context.scene, bpy.context.scene.coverbal.links[0].track_channel)
        self.assertTrue(spans)
        for s in spans:
            self.assertIn(s[annotations.LABEL_TAG], (1, 2))
        self.assertEqual(bpy.ops.coverbal.resynthesize(), {'FINISHED'})

    def test_speech_augmentation_choice_reaches_the_model(self):
        import json
        import _coverbal
        fixtures.training_armature()
        standard = _coverbal.AugmentConfig.standard().spec
        for choice, expected in (("DEFAULT", _coverbal.TrainOptions().augment.spec), (standard, standard),
                                 ("none", "none")):
            out = os.path.join(self.tmp, "augment_%d.cvb" % len(choice))
            result = bpy.ops.coverbal.train_model(directory=self.takes, output=out, latent_dim=3, iterations=5,
                                                  augment=choice, use_for_link=False)
            self.assertEqual(result, {'FINISHED'})
            prov = json.loads(_coverbal.load_model(out).provenance_json)
            self.assertEqual(prov["augment"]["copies"], expected, choice)

    def test_stop_early_ends_before_the_iteration_limit(self):
        import json
        import _coverbal
        out = os.path.join(self.tmp, "early.cvb")
        result = bpy.ops.coverbal.train_model(directory=self.takes, output=out, latent_dim=3, iterations=2000,
                                              stop_early=True, use_for_link=False)
        self.assertEqual(result, {'FINISHED'})
        timings = json.loads(_coverbal.load_model(out).provenance_json)["timings"]
        self.assertLess(timings["gpdm_iterations"], 2000)
        self.assertTrue(timings["gpdm_early_stopped"])
        self.assertGreater(timings["gpdm_validation_poses"], 0)
        self.assertLessEqual(timings["gpdm_best_iteration"], timings["gpdm_iterations"])

    def test_cancel_writes_nothing(self):
        from coverbal.core import training
        out = os.path.join(self.tmp, "cancelled.cvb")
        import _coverbal
        with self.assertRaises(_coverbal.Cancelled):
            training.train(training.find_takes(self.takes), out, 3, 30, progress=lambda f, s: f < 0.3)
        self.assertFalse(os.path.exists(out))
        self.assertEqual([n for n in os.listdir(self.tmp) if ".tmp-" in n], [])

    def test_bad_folders_are_reported(self):
        empty = os.path.join(self.tmp, "empty")
        os.makedirs(empty, exist_ok=True)
        for folder, message in ((os.path.join(self.tmp, "missing"), "training folder not found"),
                                (empty, "no .bvh takes")):
            with self.assertRaises(RuntimeError) as ctx:
                bpy.ops.coverbal.train_model(directory=folder, output=os.path.join(self.tmp, "x.cvb"))
            self.assertIn(message, str(ctx.exception))
        motion_only = os.path.join(self.tmp, "motion_only")
        os.makedirs(motion_only, exist_ok=True)
        shutil.copy(os.path.join(self.takes, "take0.bvh"), motion_only)
        with self.assertRaises(RuntimeError) as ctx:
            bpy.ops.coverbal.train_model(directory=motion_only, output=os.path.join(self.tmp, "x.cvb"))
        self.assertIn("no take", str(ctx.exception))
        broken = os.path.join(self.tmp, "broken")
        os.makedirs(broken, exist_ok=True)
        with open(os.path.join(broken, "bad.bvh"), "w") as fh:
            fh.write("HIERARCHY\nROOT Hips\n{\n")
        shutil.copy(os.path.join(self.takes, "take0.wav"), os.path.join(broken, "bad.wav"))
        with self.assertRaises(RuntimeError) as ctx:
            bpy.ops.coverbal.train_model(directory=broken, output=os.path.join(self.tmp, "x.cvb"))
        self.assertIn("bad.bvh", str(ctx.exception))


if __name__ == "__main__":
    support.run([TrainModel])

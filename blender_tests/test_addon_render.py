# SPDX-License-Identifier: GPL-3.0-or-later
"""The gesture track never shows in a render (docs/addon.md, "Where the track lives"): after Bake Gestures, Bake
All and Resynthesize, a frame inside a gesture span and one outside render the character exactly as the scene
renders without any track (Workbench, pixel for pixel); a file with colour-strip spans (an earlier version's, or
drawn by hand) renders right once opened or saved; and a rendered video carries the speech at its level.

Run: blender --background --factory-startup --python-exit-code 1 --python blender_tests/test_addon_render.py
"""
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blender_test_support as support  # noqa: E402  (puts the module and the add-on on sys.path)

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import coverbal  # noqa: E402
from test_addon_bake import training_armature  # noqa: E402

CLIP = os.path.join(support.ROOT, "assets", "speech", "jfk.flac")  # real speech, committed


def setUpModule():
    coverbal.register()


def tearDownModule():
    coverbal.unregister()


def body(arm):
    """Boxes on the arm bones, so that the character shows in a render (an armature alone renders nothing)."""
    for name in ("Spine2", "RightArm", "RightForeArm", "RightHand", "LeftArm", "LeftForeArm", "LeftHand"):
        bone = arm.data.bones[name]
        mesh = bpy.data.meshes.new("box " + name)
        h = max(bone.length, 0.04) / 2
        r = 0.03 if name != "Spine2" else 0.12
        verts = [(x, y, z) for x in (-r, r) for y in (-h, h) for z in (-r, r)]
        faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
        mesh.from_pydata(verts, [], faces)
        box = bpy.data.objects.new("box " + name, mesh)
        bpy.context.scene.collection.objects.link(box)
        box.parent, box.parent_type, box.parent_bone = arm, 'BONE', name
        box.location = (0, -h, 0)  # a bone-parented child starts at the bone's tail


class TrackNeverRenders(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        support.require_audaspace()
        cls.tmp = tempfile.mkdtemp(prefix="coverbal_render_")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def setUp(self):
        from coverbal.blender import compat
        bpy.ops.wm.read_factory_settings(use_empty=True)
        self.scene = scene = bpy.context.scene
        scene.render.fps, scene.render.fps_base = 24, 1.0
        scene.render.engine = 'BLENDER_WORKBENCH'
        scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 96, 72, 100
        scene.render.film_transparent = False
        self.arm = training_armature()
        body(self.arm)
        cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
        scene.collection.objects.link(cam)
        cam.location = (0, -2.6, 0.35)
        cam.rotation_euler = (1.5708, 0, 0)
        scene.camera = cam
        self.strip = compat.new_sound_strip(scene, "Speech", CLIP, 1, 1)
        scene.frame_start, scene.frame_end = 1, self.strip.frame_final_end - 1
        bpy.context.view_layer.objects.active = self.arm
        self.assertEqual(bpy.ops.coverbal.link_strip(strip="Speech"), {'FINISHED'})
        self.link = scene.coverbal.links[0]

    def render(self, frame, sequencer=True):
        """[H][W][4] pixels of the rendered frame (use_sequencer False: the scene as it renders without a track)."""
        scene = self.scene
        scene.render.use_sequencer = sequencer
        scene.frame_set(frame)
        path = os.path.join(self.tmp, "frame.png")
        scene.render.filepath = path
        scene.render.image_settings.file_format = 'PNG'
        bpy.ops.render.render(write_still=True)
        scene.render.use_sequencer = True
        image = bpy.data.images.load(path, check_existing=False)
        try:
            return np.array(image.pixels[:], dtype=np.float32).reshape(image.size[1], image.size[0], 4)
        finally:
            bpy.data.images.remove(image)

    def frames_in_and_out(self):
        from coverbal.blender import links
        first, count = int(self.strip.frame_final_start), int(self.strip.frame_final_duration)
        labels = links.read_track(self.scene, self.link, first, count)
        inside, outside = np.flatnonzero(labels > 0), np.flatnonzero(labels == 0)
        self.assertTrue(len(inside) and len(outside), "the bake made no span, or nothing but spans: %s" % labels)
        return first + int(inside[len(inside) // 2]), first + int(outside[len(outside) // 2])

    def assertRendersTheScene(self, what):
        from coverbal.blender import annotations
        spans = annotations.channel_spans(self.scene, self.link.track_channel)
        self.assertTrue(spans, what + ": no gesture track")
        self.assertEqual({s.type for s in spans}, {'SOUND'}, what)
        boxes = [o for o in self.scene.objects if o.type == 'MESH']
        for frame in self.frames_in_and_out():
            seen, scene_alone = self.render(frame), self.render(frame, sequencer=False)
            for box in boxes:  # the character is in the picture: hiding it changes the picture
                box.hide_render = True
            without = self.render(frame, sequencer=False)
            for box in boxes:
                box.hide_render = False
            self.assertFalse(np.array_equal(scene_alone, without), "%s: frame %d shows no character" % (what, frame))
            np.testing.assert_array_equal(seen, scene_alone, "%s: frame %d is not the scene's picture" % (what, frame))

    def test_bake_gestures(self):
        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        self.assertRendersTheScene("Bake Gestures")

    def test_bake_all_and_resynthesize(self):
        from coverbal.blender import links
        self.assertEqual(bpy.ops.coverbal.bake_all(), {'FINISHED'})
        self.assertRendersTheScene("Bake All")
        first, count = int(self.strip.frame_final_start), int(self.strip.frame_final_duration)
        edited = np.zeros(count, dtype=np.int8)
        edited[count // 4: count // 2] = 1
        links.write_track(self.scene, self.link, self.strip, edited, first)
        self.assertEqual(bpy.ops.coverbal.resynthesize(), {'FINISHED'})
        self.assertRendersTheScene("Resynthesize")

    def colour_spans_as_an_earlier_version_wrote_them(self):
        """Replaces the track's spans by colour strips with the same ranges, labels and tags."""
        from coverbal.blender import annotations, compat
        channel = self.link.track_channel
        for s in annotations.channel_spans(self.scene, channel):
            first, end, tags = int(s.frame_final_start), int(s.frame_final_end), {k: s[k] for k in s.keys()}
            compat.top_strips(self.scene).remove(s)
            colour = compat.new_color_strip(self.scene, "old span", channel, first, end)
            colour.color = annotations.GESTURE_COLOR
            for k, v in tags.items():
                colour[k] = v
        return annotations.read_channel(self.scene, channel, 1, self.strip.frame_final_end)

    def test_a_file_with_colour_spans_renders_right_once_opened(self):
        from coverbal.blender import annotations, links
        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        labels = self.colour_spans_as_an_earlier_version_wrote_them()
        signature = annotations.channel_signature(self.scene, self.link.track_channel)
        self.assertFalse(links.track_edited(self.scene, self.link))
        # What the artist saw before: inside a span the render is the strip's green, not the scene.
        self.assertGreater(float(self.render(self.frames_in_and_out()[0])[..., 1].mean()), 0.5)
        path = os.path.join(self.tmp, "older.blend")
        with _no_handlers():
            bpy.ops.wm.save_as_mainfile(filepath=path)  # saved as the earlier version saved it
        bpy.ops.wm.open_mainfile(filepath=path)
        self.scene, self.link = bpy.context.scene, bpy.context.scene.coverbal.links[0]
        self.strip = links.find_strip(self.scene, self.link)
        channel = self.link.track_channel
        self.assertEqual({s.type for s in annotations.channel_spans(self.scene, channel)}, {'SOUND'})
        np.testing.assert_array_equal(annotations.read_channel(self.scene, channel, 1, self.strip.frame_final_end),
                                      labels)
        self.assertEqual(annotations.channel_signature(self.scene, channel), signature)
        self.assertFalse(links.track_edited(self.scene, self.link))  # the upgrade is not an edit
        self.assertRendersTheScene("an earlier version's file, opened")

    def test_a_colour_strip_drawn_in_the_track_is_a_sound_span_in_the_saved_file(self):
        from coverbal.blender import annotations, compat, links
        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        channel = self.link.track_channel
        last = max(int(s.frame_final_end) for s in annotations.channel_spans(self.scene, channel))
        compat.new_color_strip(self.scene, "drawn by hand", channel, last + 2, last + 12)
        labels = annotations.read_channel(self.scene, channel, 1, last + 20)
        self.assertEqual(labels[last + 2 - 1], 1)  # the drawn strip is a span
        path = os.path.join(self.tmp, "drawn.blend")
        bpy.ops.wm.save_as_mainfile(filepath=path)
        self.assertEqual({s.type for s in annotations.channel_spans(self.scene, channel)}, {'SOUND'})
        bpy.ops.wm.open_mainfile(filepath=path)
        scene = bpy.context.scene
        self.assertEqual({s.type for s in annotations.channel_spans(scene, channel)}, {'SOUND'})
        drawn = [s for s in annotations.channel_spans(scene, channel) if s.name == "drawn by hand"]
        self.assertEqual([(s.frame_final_start, s.frame_final_end) for s in drawn], [(last + 2, last + 12)])
        np.testing.assert_array_equal(annotations.read_channel(scene, channel, 1, last + 20), labels)
        self.assertIsNotNone(links.find_strip(scene, scene.coverbal.links[0]))

    def test_a_rendered_video_carries_the_speech_at_its_level(self):
        ffmpeg = shutil.which("ffmpeg")
        if not ffmpeg:
            self.skipTest("no ffmpeg to measure the video's sound (Debian package ffmpeg)")
        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        scene = self.scene
        scene.frame_start, scene.frame_end = 1, 5 * 24  # the first 5 s of the speech
        from coverbal.blender import compat
        compat.set_video_output(scene.render)
        scene.render.ffmpeg.format = 'MPEG4'
        scene.render.ffmpeg.codec = 'H264'
        scene.render.ffmpeg.audio_codec = 'AAC'
        scene.render.ffmpeg.audio_channels = 'STEREO'  # as the file (jfk.flac is stereo)
        scene.render.filepath = os.path.join(self.tmp, "video_")
        bpy.ops.render.render(animation=True)
        videos = [f for f in os.listdir(self.tmp) if f.startswith("video_") and f.endswith(".mp4")]
        self.assertEqual(len(videos), 1, os.listdir(self.tmp))
        video = mean_volume_db(ffmpeg, os.path.join(self.tmp, videos[0]))
        speech = mean_volume_db(ffmpeg, CLIP, seconds=5.0)
        self.assertLess(abs(video - speech), 3.0, "video %.1f dB, the speech %.1f dB" % (video, speech))


class _no_handlers:
    """Saves without the add-on's save handler, as an earlier version of Coverbal saved."""

    def __enter__(self):
        from coverbal.blender import upkeep
        self.fn = upkeep._on_save
        bpy.app.handlers.save_pre.remove(self.fn)

    def __exit__(self, *exc):
        bpy.app.handlers.save_pre.append(self.fn)
        return False


def mean_volume_db(ffmpeg, path, seconds=None):
    """ffmpeg's volumedetect mean volume of a file's sound (the first `seconds` if given), in dB."""
    cmd = [ffmpeg, "-nostdin", "-v", "info", "-i", path] + (["-t", str(seconds)] if seconds else []) + \
        ["-vn", "-af", "volumedetect", "-f", "null", "-"]
    out = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, universal_newlines=True,
                         timeout=300).stdout
    for line in out.splitlines():
        if "mean_volume:" in line:
            return float(line.split("mean_volume:")[1].split()[0])
    raise AssertionError("ffmpeg measured no volume in %s:\n%s" % (path, out[-2000:]))


if __name__ == "__main__":
    support.run([TrackNeverRenders])

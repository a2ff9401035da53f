# SPDX-License-Identifier: GPL-3.0-or-later
"""Bakes speech onto a character and renders a Workbench preview with the sound, headless.

  blender --background --factory-startup --python-exit-code 1 --python scripts/render_preview.py -- \
      --speech CLIP --rig CHARACTER.fbx --out-dir DIR [--model MODEL | --bvh MOTION.bvh] [--seconds S] [--fps 24]
      [--still-frame N] [--beside REAL.bvh]

Writes DIR/preview.mp4 (H.264 + AAC, the speech muxed in), DIR/preview.png (a still) and DIR/preview.blend
(the baked scene, to open in Blender). Uses the add-on's own operators (link strip, Bake Gestures), so it
exercises exactly what an artist's button press does. With --bvh the motion of that file (e.g. what
`coverbal generate` wrote for the clip) is baked with Bake BVH Motion instead of generating it, so the
retarget can be looked at without the model (the speech is still the soundtrack). With --beside a second copy of the
character stands to the right, baked with that BVH by Bake BVH Motion: the real take of the same speech beside the
generated motion, each under a caption (scripts/demo.sh does this for a ZEGGS take where ../shared/data has one).
"""
import argparse
import math
import os
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import repo  # noqa: E402

os.environ.setdefault("COVERBAL_MODULE_DIR", repo.module_dir())  # the add-on looks here too
sys.path.insert(0, os.environ["COVERBAL_MODULE_DIR"])
sys.path.insert(0, os.environ.get("COVERBAL_ADDON_DIR", repo.ADDON))
import coverbal  # noqa: E402


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    ap = argparse.ArgumentParser(prog="render_preview.py")
    ap.add_argument("--speech", required=True)
    ap.add_argument("--rig", required=True)
    ap.add_argument("--out-dir", required=True)
    ap.add_argument("--model", default="")
    ap.add_argument("--bvh", default="", help="bake this BVH instead of generating from the speech")
    ap.add_argument("--seconds", type=float, default=0.0, help="render only the first S seconds (0 = all)")
    ap.add_argument("--fps", type=int, default=24)
    ap.add_argument("--resolution", type=int, nargs=2, default=(640, 480))
    ap.add_argument("--still-frame", type=int, default=0, help="frame of the still (0 = the most raised wrist)")
    ap.add_argument("--beside", default="", help="a BVH of the real take of the speech, baked on a second character")
    return ap.parse_args(argv)


def look_at(obj, target):
    direction = target - obj.location
    obj.rotation_euler = direction.to_track_quat('-Z', 'Y').to_euler()


def caption(scene, text, location, size):
    curve = bpy.data.curves.new("Caption " + text, 'FONT')
    curve.body, curve.size, curve.align_x = text, size, 'CENTER'
    obj = bpy.data.objects.new("Caption " + text, curve)
    obj.location = location
    obj.rotation_euler = (math.pi / 2, 0, 0)  # upright, facing the camera (-Y)
    scene.collection.objects.link(obj)
    return obj


def beside_real_take(args, scene, rig, lo, hi, height):
    """A second copy of the character to the right of the first, baked with the real take (Bake BVH Motion), and a
    caption over each; returns the point the camera looks at (between the two)."""
    from mathutils import Vector
    before = set(scene.objects)
    bpy.ops.import_scene.fbx(filepath=os.path.abspath(args.rig))
    scene.render.fps, scene.render.fps_base = args.fps, 1.0
    added = [o for o in scene.objects if o not in before]
    real = next(o for o in added if o.type == 'ARMATURE')
    width = hi.x - lo.x
    shift = Vector((max(1.0 * height, 1.4 * width), 0.0, 0.0))
    for obj in added:
        if obj.parent is None:
            obj.location += shift
    for obj in list(scene.objects):
        obj.select_set(False)
    bpy.context.view_layer.objects.active = real
    real.select_set(True)
    start = time.time()
    result = bpy.ops.coverbal.bake_bvh(filepath=os.path.abspath(args.beside), frame_start=1,
                                       max_seconds=args.seconds)  # what is rendered (0: all of it)
    if result != {'FINISHED'}:
        raise SystemExit("render_preview: baking the real take failed: %s" % result)
    print("render_preview: baked the real take %s beside it in %.2f s" % (os.path.basename(args.beside),
                                                                          time.time() - start))
    bpy.context.view_layer.objects.active = rig
    top = hi.z + 0.06 * height
    size = 0.07 * height
    centre = (lo + hi) / 2
    caption(scene, "Coverbal", Vector((centre.x, centre.y, top)), size)
    caption(scene, "real take", Vector((centre.x + shift.x, centre.y, top)), size)
    return Vector((centre.x + shift.x / 2, centre.y, lo.z + 0.62 * height))


def main():
    args = parse_args()
    args.out_dir = os.path.abspath(args.out_dir)
    os.makedirs(args.out_dir, exist_ok=True)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    coverbal.register()
    scene = bpy.context.scene
    bpy.ops.import_scene.fbx(filepath=os.path.abspath(args.rig))
    scene.render.fps, scene.render.fps_base = args.fps, 1.0  # the FBX importer sets its own rate
    rig = next(o for o in scene.objects if o.type == 'ARMATURE')
    scene.sequence_editor_create()
    from coverbal.blender import compat
    strip = compat.new_sound_strip(scene, "Speech", os.path.abspath(args.speech), 1, 1)
    bpy.context.view_layer.objects.active = rig
    rig.select_set(True)
    assert bpy.ops.coverbal.link_strip(strip="Speech") == {'FINISHED'}
    if args.model:
        scene.coverbal.links[0].model_path = os.path.abspath(args.model)
    start = time.time()
    if args.bvh:
        result = bpy.ops.coverbal.bake_bvh(filepath=os.path.abspath(args.bvh), frame_start=1)
    else:
        result = bpy.ops.coverbal.bake_gestures()
    if result != {'FINISHED'}:
        raise SystemExit("render_preview: bake failed: %s" % result)
    print("render_preview: baked %d frames in %.2f s" % (strip.frame_final_duration, time.time() - start))

    end = strip.frame_final_end - 1
    if args.seconds > 0:
        end = min(end, int(args.seconds * args.fps))
    scene.frame_start, scene.frame_end = 1, end

    # Frame the character: bounding box of the meshes at the rest frame.
    from mathutils import Vector
    meshes = [o for o in scene.objects if o.type == 'MESH'] or [rig]
    corners = [o.matrix_world @ Vector(c) for o in meshes for c in o.bound_box]
    lo = Vector([min(c[i] for c in corners) for i in range(3)])
    hi = Vector([max(c[i] for c in corners) for i in range(3)])
    centre, height = (lo + hi) / 2, hi.z - lo.z
    upper = Vector((centre.x, centre.y, lo.z + 0.68 * height))  # gestures happen in the upper body
    if args.beside:
        upper = beside_real_take(args, scene, rig, lo, hi, height)
    cam_data = bpy.data.cameras.new("Preview")
    cam_data.lens = 50
    cam = bpy.data.objects.new("Preview", cam_data)
    scene.collection.objects.link(cam)
    # The character faces -Y in Blender after the FBX import: look from the front, a little from the side. A
    # medium shot (thighs up at 50 mm, 4:3) keeps the hands large enough to read the gestures; two characters side by
    # side are seen from the front, from further away.
    distance = 1.5 * height
    if args.beside:
        distance = 3.0 * height  # 50 mm sees 0.72 x the distance across: both characters and their captions
        cam.location = upper + Vector((0.0, -distance, 0.02 * height))
    else:
        cam.location = upper + Vector((0.35 * distance, -distance, 0.05 * height))
    look_at(cam, upper)
    scene.camera = cam

    scene.render.engine = 'BLENDER_WORKBENCH'
    shading = scene.display.shading
    shading.light = 'STUDIO'
    shading.color_type = 'MATERIAL'
    shading.show_shadows = True
    shading.show_cavity = True
    scene.world = bpy.data.worlds.new("Preview")
    scene.world.color = (0.32, 0.34, 0.37)  # Workbench renders the world colour behind the character
    scene.render.resolution_x, scene.render.resolution_y = args.resolution
    scene.render.resolution_percentage = 100

    # Still: the frame with the highest right wrist, unless given.
    still = args.still_frame
    if still <= 0:
        from coverbal.blender import bake
        wrist = bake.bone_map_of(rig).get("RightHand")  # the bake's own bone map (bonemap presets, heuristics)
        wrist = wrist if wrist in rig.pose.bones else None
        best, still = -math.inf, 1
        for f in range(scene.frame_start, scene.frame_end + 1, 2):
            scene.frame_set(f)
            z = (rig.matrix_world @ rig.pose.bones[wrist].head).z if wrist else 0
            if z > best:
                best, still = z, f
    scene.frame_set(still)
    scene.render.image_settings.file_format = 'PNG'
    scene.render.filepath = os.path.join(args.out_dir, "preview.png")
    bpy.ops.render.render(write_still=True)

    compat.set_video_output(scene.render)
    scene.render.ffmpeg.format = 'MPEG4'
    scene.render.ffmpeg.codec = 'H264'
    scene.render.ffmpeg.constant_rate_factor = 'MEDIUM'
    scene.render.ffmpeg.audio_codec = 'AAC'
    scene.render.ffmpeg.audio_channels = 'STEREO'
    scene.render.filepath = os.path.join(args.out_dir, "preview.mp4")
    start = time.time()
    bpy.ops.render.render(animation=True)
    print("render_preview: rendered frames %d-%d in %.1f s" % (scene.frame_start, scene.frame_end, time.time() - start))
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(args.out_dir, "preview.blend"))
    print("render_preview: wrote %s (preview.mp4, preview.png, preview.blend)" % args.out_dir)


if __name__ == "__main__":
    main()

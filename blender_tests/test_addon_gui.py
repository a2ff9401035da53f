# SPDX-License-Identifier: GPL-3.0-or-later
"""The add-on with a real window: the modal Bake BVH Motion and Bake All (worker thread + timer), the sidebar
panels of the 3D viewport and the sequencer drawing without errors, and every text of the 3D viewport's panels
fitting the sidebar at its default width (measured with Blender's UI font).

Run like every blender_tests file (--background). It then starts a windowed Blender on a virtual X
display (xvfb-run, Debian package `xvfb`; skipped when absent) running this same file with `-- --gui`,
and checks that child's output.
"""
import os
import shutil
import subprocess
import sys
import tempfile
import types
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import blender_test_support as support  # noqa: E402

import bpy  # noqa: E402

OK_MARK = "COVERBAL_GUI_OK"


def gui_main():
    """Runs inside the windowed Blender: steps driven by a timer once the window exists."""
    import traceback
    import coverbal
    import test_addon_bake as helpers
    coverbal.register()
    tmp = tempfile.mkdtemp(prefix="coverbal_gui_")
    bvh = os.path.join(tmp, "take.bvh")
    helpers.write_bvh(bvh)
    state = {"step": 0}

    def area(kind):
        win = bpy.context.window_manager.windows[0]
        return win, next(a for a in win.screen.areas if a.type == kind)

    def finish(message):
        print(message, flush=True)
        shutil.rmtree(tmp, ignore_errors=True)
        bpy.ops.wm.quit_blender()

    def texts_too_wide(view):
        """Texts of the main panel and its sub-panels, measured with Blender's UI font, that do not fit the
        3D viewport's sidebar at its default width: full-width labels in the panel's width, property-split
        labels in their 40 % column."""
        import blf
        from coverbal.blender import panels
        import test_addon_workflow as workflow
        region = next(r for r in view.regions if r.type == 'UI')
        scale = bpy.context.preferences.system.ui_scale
        try:
            blf.size(0, 11 * scale, 72)
        except TypeError:
            blf.size(0, 11 * scale)
        usable = region.width - 40 * scale  # panel margins and an icon
        out = []
        state["texts"] = 0
        for cls in (panels.COVERBAL_PT_view3d, *panels.SUB_PANELS):
            if cls.bl_space_type != 'VIEW_3D':
                continue
            rec = workflow.Recorder()
            cls.draw(types.SimpleNamespace(layout=rec), bpy.context)
            for entry in rec.log:
                state["texts"] += entry[0] in ("label", "prop")
                if entry[0] == "label" and blf.dimensions(0, entry[1])[0] > usable:
                    out.append(entry[1])
                elif entry[0] == "prop" and isinstance(entry[2], str) and entry[1] != "edited_track" and \
                        blf.dimensions(0, entry[2])[0] > 0.4 * usable:
                    out.append(entry[2])
        print("sidebar width %d px, usable %d px" % (region.width, usable), flush=True)
        return out

    def annotations_color_spans():
        from coverbal.blender import annotations
        scene = bpy.context.scene
        return annotations.color_spans(scene, scene.coverbal.links[0].track_channel)

    def drawn_span_type():
        from coverbal.blender import annotations
        scene = bpy.context.scene
        return ",".join(x.type for x in annotations.channel_spans(scene, scene.coverbal.links[0].track_channel)
                        if x.name == "drawn")

    def step():
        try:
            if state["step"] == 0:
                for o in list(bpy.data.objects):
                    bpy.data.objects.remove(o)
                obj = helpers.training_armature()
                bpy.context.scene.render.fps = 30
                win, view = area('VIEW_3D')
                view.spaces[0].show_region_ui = True
                with bpy.context.temp_override(window=win, area=view):
                    result = bpy.ops.coverbal.bake_bvh('INVOKE_DEFAULT', filepath=bvh, frame_start=1)
                if result != {'RUNNING_MODAL'}:
                    finish("modal bake did not start: %s" % result)
                    return None
            else:
                obj = bpy.data.objects["Speaker"]
                ad = obj.animation_data
                if ad is None or ad.action is None:
                    if state["step"] > 80:
                        finish("modal bake did not finish")
                        return None
                elif "frames" not in state:
                    state["frames"] = int(ad.action.frame_range[1])
                    win, view = area('VIEW_3D')
                    bpy.ops.wm.redraw_timer(type='DRAW_WIN_SWAP', iterations=1)
                    # The speech workflow: link a strip, then Bake All from the sidebar runs as a modal job.
                    from coverbal.blender import compat
                    scene = bpy.context.scene
                    compat.new_sound_strip(scene, "Speech", os.path.join(support.ROOT, "assets", "speech",
                                                                          "jfk.flac"), 1, 1)
                    bpy.context.view_layer.objects.active = obj
                    with bpy.context.temp_override(window=win, area=view):
                        bpy.ops.coverbal.link_strip(strip="Speech")
                        result = bpy.ops.coverbal.bake_all('INVOKE_DEFAULT')
                    if result != {'RUNNING_MODAL'}:
                        finish("modal Bake All did not start: %s" % result)
                        return None
                    state["bake_all_started"] = state["step"]
                elif "Speaker: Speech" not in bpy.data.actions:
                    if state["step"] - state["bake_all_started"] > 600:
                        finish("modal Bake All did not finish")
                        return None
                elif "drawn" not in state:
                    # The artist draws a colour strip in the gesture track: it must become a silent sound span
                    # on its own soon after (upkeep: a depsgraph update schedules it on a timer).
                    from coverbal.blender import annotations, compat
                    scene = bpy.context.scene
                    channel = scene.coverbal.links[0].track_channel
                    last = max(int(x.frame_final_end) for x in annotations.channel_spans(scene, channel))
                    compat.new_color_strip(scene, "drawn", channel, last + 2, last + 20)
                    state["drawn"] = state["step"]
                elif annotations_color_spans():
                    if state["step"] - state["drawn"] > 100:
                        finish("the colour strip drawn in the track is still a colour strip")
                        return None
                elif "renamed" not in state:
                    print("drawn colour strip became a %s span after %d steps"
                          % (drawn_span_type(), state["step"] - state["drawn"]), flush=True)
                    # The artist renames the sound strip: the link's Speech field follows at once.
                    from coverbal.blender import compat
                    compat.find_strip(bpy.context.scene, "Speech").name = "Interview"
                    state["renamed"] = state["step"]
                elif bpy.context.scene.coverbal.links[0].strip != "Interview":
                    if state["step"] - state["renamed"] > 100:
                        finish("the link still shows the old strip name after a rename")
                        return None
                else:
                    print("the link shows the renamed strip after %d steps" % (state["step"] - state["renamed"]),
                          flush=True)
                    win, view = area('VIEW_3D')
                    bpy.ops.wm.redraw_timer(type='DRAW_WIN_SWAP', iterations=1)
                    too_wide = texts_too_wide(view)
                    if too_wide:
                        finish("texts wider than the default sidebar: %s" % too_wide)
                        return None
                    view.type = 'SEQUENCE_EDITOR'
                    view.spaces[0].show_region_ui = True
                    bpy.ops.wm.redraw_timer(type='DRAW_WIN_SWAP', iterations=1)
                    finish("%s frames=%d texts_fit=%d" % (OK_MARK, state["frames"], state["texts"]))
                    return None
        except Exception:
            traceback.print_exc()
            finish("exception in GUI steps")
            return None
        state["step"] += 1
        return 0.1

    bpy.app.timers.register(step, first_interval=1.0)


class WindowedBlender(unittest.TestCase):
    def test_modal_bake_and_panels(self):
        if support.on_bpy_module():
            self.skipTest("PyPI's bpy module has no window (blender_tests/bpy_blender.py)")
        xvfb = shutil.which("xvfb-run")
        if xvfb is None:
            self.skipTest("xvfb-run not installed (Debian package xvfb): no virtual display for a window")
        cmd = [xvfb, "-a", "-s", "-screen 0 1280x800x24", bpy.app.binary_path, "--factory-startup",
               "--python", os.path.abspath(__file__), "--", "--gui"]
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, errors="replace",
                              timeout=180, env=dict(os.environ))
        out = proc.stdout
        self.assertIn(OK_MARK + " frames=61", out, out[-3000:])  # 2 s at 30 fps from frame 1
        self.assertIn("Coverbal: baked 1 of 1 links", out)  # Bake All, started modal from the sidebar
        self.assertIn("drawn colour strip became a SOUND span", out)
        self.assertIn("the link shows the renamed strip", out)
        fit = int(out.split("texts_fit=")[1].split()[0])
        self.assertGreater(fit, 20)  # the panel's texts were measured (and all fit)
        # A traceback in the child (e.g. a panel's draw failing) must fail this test; our own marker aside.
        self.assertNotIn("Traceback", out, out[-3000:])


if __name__ == "__main__":
    if "--gui" in sys.argv:
        gui_main()
    else:
        support.run([WindowedBlender])

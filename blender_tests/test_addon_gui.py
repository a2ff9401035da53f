# SPDX-License-Identifier: GPL-3.0-or-later
"""The add-on with a real window: the modal Bake BVH Motion and Bake All (worker thread + timer), a colour strip
drawn in the gesture track, a strip rename, and no text of the sidebars cut short.

The text measure is what Blender draws (blender_tests/sidebar_shots.py): the Coverbal tab of the 3D viewport's and
the sequencer's sidebar at their default widths, every sub-panel open, drawn once with the UI font and once
with a copy whose ellipsis is blank; any difference is a text Blender cut. Measured at UI scale 1.0 and 0.8, with
no link yet (the hint) and with two characters linked, one baked from an edited track (list rows, status, bone
map). A label known to be too long is measured first, so a measure gone blind fails too.

Run like every blender_tests file (--background). It then starts a windowed Blender on a virtual X display
(xvfb-run, Debian package `xvfb`; skipped when absent) running this same file with `-- --gui`, and checks that
child's output. COVERBAL_GUI_SHOTS=<folder> keeps the sidebars' pictures there (docs/images/ come from it).
"""
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import blender_test_support as support  # noqa: E402
import sidebar_shots as shots  # noqa: E402

import bpy  # noqa: E402

OK_MARK = "COVERBAL_GUI_OK"
RESULT_MARK = "COVERBAL_GUI_TEXTS "
FONTS_VAR = "COVERBAL_GUI_PROBE_FONTS"
SHOTS_VAR = "COVERBAL_GUI_SHOTS"
WINDOW = (1280, 1600)  # tall enough for the Coverbal tab with every sub-panel open
SCALES = (1.0, 0.8)
# The empty-list hint as the review found it cut ("Start here: select the c... add a soun...uencer: Add").
TOO_LONG = "Start here: select the character and add a sound strip in the sequencer: Add > Sound"


def gui_main():
    """Runs inside the windowed Blender: a generator of steps, one per timer tick, once the window exists."""
    import traceback
    import coverbal
    from coverbal.blender import panels
    import test_addon_bake as helpers

    prefs = bpy.context.preferences
    prefs.view.show_splash = False
    prefs.system.use_region_overlap = False  # an opaque sidebar: its empty bottom is one colour
    plain_font, blank_font = os.environ[FONTS_VAR].split(os.pathsep)
    keep = os.environ.get(SHOTS_VAR)
    # Every sub-panel open, and a note of which sidebar drew the main panel (the Coverbal tab is the active one).
    for cls in panels.SUB_PANELS:
        cls.bl_options = set(cls.bl_options) - {'DEFAULT_CLOSED'}
    drawn = set()
    main_draw = panels._Main.draw

    def noting_draw(self, context):
        drawn.add(context.area.type)
        main_draw(self, context)
    panels._Main.draw = noting_draw
    coverbal.register()

    class COVERBAL_PT_probe_cut(bpy.types.Panel):
        bl_label = "Probe"
        bl_space_type = 'VIEW_3D'
        bl_region_type = 'UI'
        bl_category = "Coverbal"

        def draw(self, context):
            self.layout.label(text=TOO_LONG)

    capture = shots.RegionCapture(bpy)
    tmp = tempfile.mkdtemp(prefix="coverbal_gui_")
    bvh = os.path.join(tmp, "take.bvh")
    helpers.write_bvh(bvh)
    results = []

    def window_area(kind):
        win = bpy.context.window_manager.windows[0]
        return win, next(a for a in win.screen.areas if a.type == kind)

    def redraw():
        bpy.ops.wm.redraw_timer(type='DRAW_WIN_SWAP', iterations=1)

    def wait_until(condition, ticks, what):
        for _ in range(ticks):
            if condition():
                return
            yield
        raise RuntimeError("timed out waiting for " + what)

    def show_coverbal_tab(kind):
        """Clicks down the sidebar's tab strip until the Coverbal tab is the one drawn."""
        win, area = window_area(kind)
        area.spaces[0].show_region_ui = True
        yield
        region = next(r for r in area.regions if r.type == 'UI')
        for k in range(60):
            drawn.discard(kind)
            redraw()
            yield
            if kind in drawn:
                return
            x, y = region.x + region.width - int(8 * prefs.view.ui_scale), region.y + region.height - 6 - 8 * k
            win.event_simulate(type='MOUSEMOVE', value='NOTHING', x=x, y=y)
            win.event_simulate(type='LEFTMOUSE', value='PRESS', x=x, y=y)
            win.event_simulate(type='LEFTMOUSE', value='RELEASE', x=x, y=y)
            yield
        raise RuntimeError("no Coverbal tab found in the %s sidebar" % kind)

    def measure(kind, state_name, scale):
        prefs.view.ui_scale = scale
        yield from show_coverbal_tab(kind)
        win, area = window_area(kind)
        region = next(r for r in area.regions if r.type == 'UI')
        pictures = []
        for font in (plain_font, blank_font):
            prefs.view.font_path_ui = font
            yield
            capture.request(kind)
            redraw()
            yield from wait_until(lambda: kind in capture.pictures, 20, "a draw of the %s sidebar" % kind)
            pictures.append(capture.take(kind))
        prefs.view.font_path_ui = plain_font
        cuts = shots.ellipses(*pictures)
        name = "%s_%s_%d" % (kind.lower(), state_name, round(scale * 100))
        if keep:
            shots.save_png(bpy, pictures[0], os.path.join(keep, name + ".png"), cuts)
        results.append(dict(name=name, width=region.width, cuts=cuts,
                            fits=shots.empty_bottom_rows(pictures[0], int(24 * scale))))
        print("measured %s: sidebar %d px wide, %d cut text line(s) %s" % (name, region.width, len(cuts), cuts),
              flush=True)

    def script():
        for o in list(bpy.data.objects):
            bpy.data.objects.remove(o)
        obj = helpers.training_armature()
        bpy.context.view_layer.objects.active = obj
        bpy.context.scene.render.fps = 30
        win, view = window_area('VIEW_3D')
        with bpy.context.temp_override(window=win, area=view):
            result = bpy.ops.coverbal.bake_bvh('INVOKE_DEFAULT', filepath=bvh, frame_start=1)
        if result != {'RUNNING_MODAL'}:
            raise RuntimeError("modal bake did not start: %s" % result)
        yield from wait_until(lambda: obj.animation_data is not None and obj.animation_data.action is not None,
                              80, "the modal BVH bake")
        print("bvh frames=%d" % int(obj.animation_data.action.frame_range[1]), flush=True)

        # The measure itself must see a label known to be too long: one cut line more with the probe than without.
        bpy.utils.register_class(COVERBAL_PT_probe_cut)
        yield from measure('VIEW_3D', "probe", 1.0)
        bpy.utils.unregister_class(COVERBAL_PT_probe_cut)
        for scale in SCALES:
            yield from measure('VIEW_3D', "start", scale)

        # The speech workflow: link a strip, then Bake All from the sidebar runs as a modal job.
        from coverbal.blender import annotations, compat
        scene = bpy.context.scene
        speech = os.path.join(support.ROOT, "assets", "speech", "jfk.flac")
        compat.new_sound_strip(scene, "Speech", speech, 1, 1)
        prefs.view.ui_scale = 1.0
        win, view = window_area('VIEW_3D')
        with bpy.context.temp_override(window=win, area=view):
            bpy.ops.coverbal.link_strip(strip="Speech")
            result = bpy.ops.coverbal.bake_all('INVOKE_DEFAULT')
        if result != {'RUNNING_MODAL'}:
            raise RuntimeError("modal Bake All did not start: %s" % result)
        yield from wait_until(lambda: "Speaker: Speech" in bpy.data.actions, 600, "the modal Bake All")

        # The artist draws a colour strip in the gesture track: it must become a silent sound span on its own soon
        # after (upkeep: a depsgraph update schedules it on a timer).
        channel = scene.coverbal.links[0].track_channel
        last = max(int(x.frame_final_end) for x in annotations.channel_spans(scene, channel))
        compat.new_color_strip(scene, "drawn", channel, last + 2, last + 20)
        yield from wait_until(lambda: not annotations.color_spans(scene, channel), 100,
                              "the colour strip drawn in the track to become a span")
        print("drawn colour strip became a %s span" % ",".join(
            x.type for x in annotations.channel_spans(scene, channel) if x.name == "drawn"), flush=True)

        # Resynthesize from the edited track (a modal job from the sidebar): the status the review found cut.
        with bpy.context.temp_override(window=win, area=view):
            result = bpy.ops.coverbal.resynthesize('INVOKE_DEFAULT')
        if result != {'RUNNING_MODAL'}:
            raise RuntimeError("modal Resynthesize did not start: %s" % result)
        from coverbal.blender import links
        yield from wait_until(lambda: links.status(scene, scene.coverbal.links[0])[1] == "Baked from your edited track",
                              600, "Resynthesize to bake from the edited track")

        # Live Gestures from the sidebar with Record on: paced by the clock (11 s of speech), the rig posed by the timer
        # while it runs, the recording written when the strip ends.
        forearm = obj.pose.bones["RightForeArm"]
        scene.coverbal.live_record = True
        with bpy.context.temp_override(window=win, area=view):
            result = bpy.ops.coverbal.live_gestures('INVOKE_DEFAULT')
        if result != {'RUNNING_MODAL'}:
            raise RuntimeError("modal Live Gestures did not start: %s" % result)
        still = tuple(forearm.rotation_quaternion)
        yield from wait_until(lambda: tuple(forearm.rotation_quaternion) != still, 300, "the live pose to move the rig")
        yield from wait_until(lambda: "Speaker: Speech (live)" in bpy.data.actions, 600, "the live run's recording")
        print("live recording: %d keys on the forearm" % len(next(
            fc for fc in compat.action_fcurves(bpy.data.actions["Speaker: Speech (live)"])
            if fc.data_path.endswith('"RightForeArm"].rotation_quaternion')).keyframe_points), flush=True)

        # The same from a microphone: an ALSA capture device that plays jfk.flac, made in this Blender's own HOME
        # (the hermetic one of blender_tests/run.py), read for 3 s by the modal run, its recording from the current
        # frame.
        mic = "coverbal_gui_mic"
        played, why = support.microphone_playing(mic, speech, tmp)
        if played is None:
            print("live microphone: skipped, %s" % why, flush=True)
        else:
            scene.coverbal.live_source, scene.coverbal.live_device = 'MICROPHONE', mic
            scene.frame_current = 12
            with bpy.context.temp_override(window=win, area=view):
                result = bpy.ops.coverbal.live_gestures('INVOKE_DEFAULT', seconds=3.0)
            if result != {'RUNNING_MODAL'}:
                raise RuntimeError("modal Live Gestures from the microphone did not start: %s" % result)
            yield from wait_until(lambda: "Speaker: Microphone (live)" in bpy.data.actions, 600,
                                  "the microphone run's recording")
            keys = next(fc for fc in compat.action_fcurves(bpy.data.actions["Speaker: Microphone (live)"])
                        if fc.data_path.endswith('"RightForeArm"].rotation_quaternion')).keyframe_points
            print("live microphone recording: %d keys from frame %d" % (len(keys), keys[0].co[0]), flush=True)
            scene.coverbal.live_source = 'STRIP'
        scene.coverbal.live_record = False

        # The artist renames the sound strip: the link's Speech field follows at once.
        compat.find_strip(scene, "Speech").name = "Interview"
        yield from wait_until(lambda: scene.coverbal.links[0].strip == "Interview", 100,
                              "the link to show the renamed strip")
        print("the link shows the renamed strip", flush=True)

        # A second character on a second strip, the first link selected: list rows to tell apart.
        other = helpers.training_armature("Listener")
        compat.new_sound_strip(scene, "Reply", speech, 3, 400)
        bpy.context.view_layer.objects.active = other
        with bpy.context.temp_override(window=win, area=view):
            bpy.ops.coverbal.link_strip(strip="Reply")
        bpy.context.view_layer.objects.active = obj
        scene.coverbal.link_index = 0
        print("status: %s" % (panels.links.status(scene, scene.coverbal.links[0]),), flush=True)
        for kind in ('VIEW_3D', 'SEQUENCE_EDITOR'):
            if kind == 'SEQUENCE_EDITOR':
                view.type = 'SEQUENCE_EDITOR'
                yield
            for scale in SCALES:
                yield from measure(kind, "baked", scale)
        print(RESULT_MARK + json.dumps(results), flush=True)
        print(OK_MARK, flush=True)

    steps = script()

    def tick():
        try:
            next(steps)
            return 0.1
        except StopIteration:
            pass
        except Exception:
            traceback.print_exc()
            print("exception in GUI steps", flush=True)
        capture.remove()
        shutil.rmtree(tmp, ignore_errors=True)
        bpy.ops.wm.quit_blender()
        return None

    bpy.app.timers.register(tick, first_interval=1.0)


class WindowedBlender(unittest.TestCase):
    def test_modal_jobs_and_sidebar_texts(self):
        if support.on_bpy_module():
            self.skipTest("PyPI's bpy module has no window (blender_tests/bpy_blender.py)")
        xvfb = shutil.which("xvfb-run")
        if xvfb is None:
            self.skipTest("xvfb-run not installed (Debian package xvfb): no virtual display for a window")
        tmp = tempfile.mkdtemp(prefix="coverbal_gui_fonts_")
        self.addCleanup(shutil.rmtree, tmp, True)
        fonts = shots.make_probe_fonts(
            shots.ui_font_path(bpy.utils.system_resource('DATAFILES', path="fonts")), tmp)
        env = dict(os.environ)
        env[FONTS_VAR] = os.pathsep.join(fonts)
        cmd = [xvfb, "-a", "-s", "-screen 0 %dx%dx24" % WINDOW, bpy.app.binary_path, "--factory-startup",
               "--enable-event-simulate", "-p", "0", "0", str(WINDOW[0]), str(WINDOW[1]),
               "--python", os.path.abspath(__file__), "--", "--gui"]
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, errors="replace",
                              timeout=300, env=env)
        out = proc.stdout
        self.assertIn(OK_MARK, out, out[-3000:])
        self.assertIn("bvh frames=61", out)  # 2 s at 30 fps from frame 1
        self.assertIn("Coverbal: baked 1 of 1 links", out)  # Bake All, started modal from the sidebar
        self.assertIn("drawn colour strip became a SOUND span", out)
        self.assertIn("the link shows the renamed strip", out)
        self.assertIn("Baked from your edited track", out)  # the status the review found cut
        # Live Gestures from the sidebar, paced by the clock: the rig moved and Record kept every 30 fps frame of the
        # 11 s strip (the scene runs at 30 fps here).
        keys = re.search(r"live recording: (\d+) keys on the forearm", out)
        self.assertIsNotNone(keys, out[-3000:])
        self.assertLessEqual(abs(int(keys.group(1)) - 11.0 * 30), 10)
        # And from a microphone, ended by its 3 s: 90 frames at 30 fps, from the frame that was current.
        if "live microphone: skipped" not in out:
            mic = re.search(r"live microphone recording: (\d+) keys from frame (\d+)", out)
            self.assertIsNotNone(mic, out[-3000:])
            self.assertLessEqual(abs(int(mic.group(1)) - 3 * 30), 3)
            self.assertEqual(int(mic.group(2)), 12)
        # A traceback in the child (e.g. a panel's draw failing) must fail this test.
        self.assertNotIn("Traceback", out, out[-3000:])
        results = {r["name"]: r for r in json.loads(out.split(RESULT_MARK)[1].splitlines()[0])}
        probe, start = results["view_3d_probe_100"], results["view_3d_start_100"]
        self.assertEqual(len(probe["cuts"]), len(start["cuts"]) + 1,
                         "the measure did not see the probe's label cut: %s" % probe)
        self.assertGreater(start["width"], 150)
        where = os.environ.get(SHOTS_VAR) or "(set %s=<folder> to keep the screenshots)" % SHOTS_VAR
        for name, r in results.items():
            if name == "view_3d_probe_100":
                continue
            self.assertEqual(r["cuts"], [], "%s: text cut short at these boxes (top, bottom, left, right) of the "
                             "%d px sidebar; screenshots: %s" % (name, r["width"], where))
            self.assertTrue(r["fits"], "%s: the sidebar's content runs past its bottom" % name)


if __name__ == "__main__":
    if "--gui" in sys.argv:
        gui_main()
    else:
        support.run([WindowedBlender])

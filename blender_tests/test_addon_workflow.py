# SPDX-License-Identifier: GPL-3.0-or-later
"""An artist's session in the sidebar, scripted: link, bake, edit the gesture track by hand, resynthesize, rename
the strip, re-bake an edited track, Bake All as a job (cancelled and finished), two characters on one strip, a
duplicated character, and the panel that leads with this workflow.

The scene is generated here (a training-skeleton armature, the committed jfk.flac at a frame and trim the add-on
has not seen elsewhere, 24 fps); the bundled demo model generates.
"""
import os
import shutil
import sys
import tempfile
import types
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blender_test_support as support  # noqa: E402

import bpy  # noqa: E402
import numpy as np  # noqa: E402

import coverbal  # noqa: E402
import test_addon_bake as fixtures  # noqa: E402
import test_addon_jobs as fakes  # noqa: E402

CLIP = os.path.join(support.ROOT, "assets", "speech", "jfk.flac")  # 11 s of real speech
STRIP_START = 30
TRIM = 9


def setUpModule():
    coverbal.register()


def tearDownModule():
    coverbal.unregister()


class Session(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="coverbal_workflow_")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def setUp(self):
        from coverbal.blender import annotations, compat, links, ops_links, panels
        self.annotations, self.compat, self.links, self.ops_links, self.panels = (annotations, compat, links,
                                                                                  ops_links, panels)
        bpy.ops.wm.read_factory_settings(use_empty=True)
        self.scene = bpy.context.scene
        self.scene.render.fps, self.scene.render.fps_base = 24, 1.0

    def sound(self, name="Interview", path=CLIP, start=STRIP_START, channel=1):
        strip = support.new_sound_strip(self.scene, name, path, channel, start)
        strip.frame_offset_start = TRIM
        return strip

    def link(self, obj, strip):
        bpy.context.view_layer.objects.active = obj
        self.assertEqual(bpy.ops.coverbal.link_strip(strip=strip.name), {'FINISHED'})
        return self.scene.coverbal.links[self.scene.coverbal.link_index]

    def wrist_heights(self, obj, first, count):
        hands = [obj.pose.bones["RightHand"], obj.pose.bones["LeftHand"]]
        out = np.empty(count)
        for k in range(count):
            self.scene.frame_set(first + k)
            out[k] = max((obj.matrix_world @ h.head).z for h in hands)
        return out

    def own_actions(self):
        return sorted(a.name for a in bpy.data.actions if "coverbal_source" in a.keys())


class ArtistSession(Session):
    def test_bake_edit_by_hand_resynthesize_rename_rebake(self):
        links, annotations = self.links, self.annotations
        obj = fixtures.training_armature("Ada")
        strip = self.sound()
        first, n = int(strip.frame_final_start), int(strip.frame_final_duration)
        self.assertLess(self.scene.frame_end, first + n - 1)  # the factory range would cut the speech
        link = self.link(obj, strip)
        self.assertEqual(links.status(self.scene, link), ('INFO', "Not baked yet"))

        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        self.assertEqual(self.own_actions(), ["Ada: Interview"])
        self.assertEqual(obj.animation_data.action.name, "Ada: Interview")
        self.assertEqual(self.scene.frame_end, first + n - 1)  # fitted to the strip
        channel = link.track_channel
        self.assertGreater(channel, strip.channel)
        self.assertEqual(self.compat.channel_name(self.scene, channel), "Gestures: Ada")
        self.assertEqual(links.status(self.scene, link)[1], "Baked")
        generated = annotations.channel_spans(self.scene, channel)
        self.assertTrue(generated, "the demo model found no gesture in 11 s of speech")

        # The artist deletes every generated span and adds one by hand at the playhead, 2 s long.
        for s in generated:
            self.compat.top_strips(self.scene).remove(s)
        self.assertEqual(links.status(self.scene, link)[1], "Track edited: Resynthesize")
        span_first = first + n // 2
        self.scene.frame_current = span_first
        self.assertEqual(bpy.ops.coverbal.add_gesture_span(seconds=2.0), {'FINISHED'})
        spans = annotations.channel_spans(self.scene, channel)
        self.assertEqual([(s.frame_final_start, s.frame_final_end) for s in spans], [(span_first, span_first + 48)])
        self.assertFalse(any(k in spans[0].keys() for k in (annotations.GESTURE_TAG, annotations.TRACK_TAG)))

        self.assertEqual(bpy.ops.coverbal.resynthesize(), {'FINISHED'})
        heights = self.wrist_heights(obj, first, n)
        a, b = span_first - first, span_first - first + 48
        inside = heights[a + 12:b - 6]           # allow the GP transition into the span
        outside = np.concatenate([heights[:a - 12], heights[b + 24:]])
        rest = heights[:a - 12]
        self.assertGreater(inside.mean(), outside.mean() + 0.05, "hands not raised within the span")
        self.assertLess(np.ptp(rest), 0.25 * np.ptp(heights), "hands moving outside the span")
        self.assertEqual(links.status(self.scene, link)[1], "Baked from your edited track")

        # Renaming the strip keeps the link (by the identity stored on the strip) and renames the action.
        strip.name = "Interview take 2"
        self.assertEqual(links.find_strip(self.scene, link), strip)
        self.assertEqual(bpy.ops.coverbal.resynthesize(), {'FINISHED'})
        self.assertEqual(link.strip, "Interview take 2")
        self.assertEqual(self.own_actions(), ["Ada: Interview take 2"])
        np.testing.assert_allclose(self.wrist_heights(obj, first, n), heights, atol=1e-4)

        # Bake Gestures on the edited track from a script: the edit is kept (and the motion rebuilt from it).
        edited = annotations.channel_signature(self.scene, channel)
        self.assertNotEqual(edited, link.track_signature)
        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        self.assertEqual(annotations.channel_signature(self.scene, channel), edited)
        np.testing.assert_allclose(self.wrist_heights(obj, first, n), heights, atol=1e-4)
        self.assertEqual(bpy.ops.coverbal.bake_gestures(edited_track='KEEP'), {'FINISHED'})
        self.assertEqual(annotations.channel_signature(self.scene, channel), edited)
        # ... unless the artist chooses to replace it.
        self.assertEqual(bpy.ops.coverbal.bake_gestures(edited_track='REPLACE'), {'FINISHED'})
        self.assertNotEqual(annotations.channel_signature(self.scene, channel), edited)
        self.assertEqual(annotations.channel_signature(self.scene, channel), link.track_signature)
        self.assertEqual(self.own_actions(), ["Ada: Interview take 2"])

    def test_a_new_color_strip_in_an_emptied_track_counts(self):
        obj = fixtures.training_armature("Ada")
        strip = self.sound()
        link = self.link(obj, strip)
        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        first, n = int(strip.frame_final_start), int(strip.frame_final_duration)
        for s in self.annotations.channel_spans(self.scene, link.track_channel):
            self.compat.top_strips(self.scene).remove(s)
        self.assertEqual(bpy.ops.coverbal.resynthesize(), {'FINISHED'})  # empty track: explicitly no gesture
        still = self.wrist_heights(obj, first, n)
        self.compat.new_color_strip(self.scene, "my span", link.track_channel, first + 40, first + 100)
        np.testing.assert_array_equal(np.flatnonzero(self.links.read_track(self.scene, link, first, n)),
                                      np.arange(40, 100))
        self.assertEqual(bpy.ops.coverbal.resynthesize(), {'FINISHED'})
        moved = self.wrist_heights(obj, first, n)
        raised = moved[52:94].mean()  # the span's frames 40-99, less the transitions
        self.assertGreater(raised, still.max() + 0.05)  # higher than the rest motion ever gets
        self.assertLess(max(moved[:28].max(), moved[112:].max()), raised - 0.05)  # and only there

    def test_missing_sound_file_shows_in_the_status(self):
        gone = os.path.join(self.tmp, "gone.flac")
        shutil.copy(CLIP, gone)
        link = self.link(fixtures.training_armature("Ada"), self.sound(path=gone))
        os.remove(gone)
        icon, text = self.links.status(self.scene, link)
        self.assertEqual(icon, 'ERROR')
        self.assertIn("Sound file not found", text)
        self.assertIn("gone.flac", text)

    def test_missing_sound_file_greys_bake_with_the_reason_in_both_sidebars(self):
        """Bake Gestures used to stay clickable, ask Keep/Replace first and only then fail: its poll now refuses
        with the reason, and both sidebars show the same status line."""
        gone = os.path.join(self.tmp, "gone2.flac")
        shutil.copy(CLIP, gone)
        self.link(fixtures.training_armature("Ada"), self.sound(path=gone))
        self.assertTrue(bpy.ops.coverbal.bake_gestures.poll())
        os.remove(gone)
        self.assertFalse(bpy.ops.coverbal.bake_gestures.poll())
        with self.assertRaises(RuntimeError) as ctx:
            bpy.ops.coverbal.bake_gestures('INVOKE_DEFAULT')
        self.assertIn("Cannot bake: sound file not found", str(ctx.exception))
        self.assertIn("gone2.flac", str(ctx.exception))
        status = []
        for main in (self.panels.COVERBAL_PT_view3d, self.panels.COVERBAL_PT_sequencer):
            rec = Recorder()
            main.draw(types.SimpleNamespace(layout=rec), bpy.context)
            status.append([e[1] for e in rec.log if e[0] == "label" and "not found" in e[1]])
        self.assertTrue(status[0], status)
        self.assertEqual(status[0], status[1])


class TrackEditing(Session):
    """No speech model needed: spans over the preview range, a file from before links had identities."""

    def test_span_over_the_preview_range_with_a_level(self):
        link = self.link(fixtures.training_armature("Ada"), self.sound())
        self.scene.use_preview_range = True
        self.scene.frame_preview_start, self.scene.frame_preview_end = 60, 90
        self.assertEqual(bpy.ops.coverbal.add_gesture_span(level=2), {'FINISHED'})
        spans = self.annotations.channel_spans(self.scene, link.track_channel)
        self.assertEqual([(s.frame_final_start, s.frame_final_end, s[self.annotations.LABEL_TAG]) for s in spans],
                         [(60, 91, 2)])
        self.assertEqual(self.compat.channel_name(self.scene, link.track_channel), "Gestures: Ada")
        self.scene.frame_preview_start, self.scene.frame_preview_end = 1, 10  # before the audible part
        with self.assertRaises(RuntimeError) as ctx:
            bpy.ops.coverbal.add_gesture_span()
        self.assertIn("outside", str(ctx.exception))

    def test_link_from_an_older_file_finds_its_strip_and_track(self):
        obj = fixtures.training_armature("Ada")
        strip = self.sound()
        link = self.scene.coverbal.links.add()  # as older versions saved it: strip by name, tagged spans
        link.armature = obj
        link.strip = strip.name
        self.annotations.write_channel(self.scene, 3, np.array([0, 1, 1, 0]), 40,
                                       tags={self.annotations.GESTURE_TAG: strip.name})
        self.assertEqual(self.links.find_strip(self.scene, link), strip)
        self.assertEqual(self.links.track_channel(self.scene, link), 3)
        np.testing.assert_array_equal(self.links.read_track(self.scene, link, 40, 4), [0, 1, 1, 0])
        self.assertEqual(self.links.sync(self.scene, link), strip)
        self.assertTrue(link.uid and link.strip_uid == strip[self.links.STRIP_UID_KEY])
        strip.name = "Renamed"
        self.assertEqual(self.links.find_strip(self.scene, link), strip)


class Characters(Session):
    def test_two_characters_on_one_strip_get_their_own_tracks(self):
        a, b = fixtures.training_armature("Ada"), fixtures.training_armature("Bo")
        strip = self.sound()
        la, lb = self.link(a, strip), self.link(b, strip)
        self.assertEqual(len(self.scene.coverbal.links), 2)
        self.assertEqual(bpy.ops.coverbal.bake_all(), {'FINISHED'})
        self.assertEqual(self.own_actions(), ["Ada: Interview", "Bo: Interview"])
        self.assertNotEqual(la.track_channel, lb.track_channel)
        self.assertEqual(self.compat.channel_name(self.scene, lb.track_channel), "Gestures: Bo")
        # Editing Bo's track leaves Ada's alone.
        for s in self.annotations.channel_spans(self.scene, lb.track_channel):
            self.compat.top_strips(self.scene).remove(s)
        self.assertTrue(self.links.track_edited(self.scene, lb))
        self.assertFalse(self.links.track_edited(self.scene, la))

    def test_duplicated_character_gets_its_own_action_without_orphans(self):
        a = fixtures.training_armature("Ada")
        strip = self.sound()
        self.link(a, strip)
        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        bpy.ops.object.select_all(action='DESELECT')
        a.select_set(True)
        bpy.context.view_layer.objects.active = a
        bpy.ops.object.duplicate()  # Shift+D (the default preferences duplicate the action too)
        copy = bpy.context.active_object
        self.assertNotEqual(copy, a)
        self.link(copy, strip)
        self.assertEqual(bpy.ops.coverbal.bake_all(), {'FINISHED'})
        self.assertEqual(self.own_actions(), sorted(["Ada: Interview", "%s: Interview" % copy.name]))
        self.assertEqual(copy.animation_data.action.name, "%s: Interview" % copy.name)
        self.assertEqual(a.animation_data.action.name, "Ada: Interview")
        self.assertEqual([x.name for x in bpy.data.actions if x.users <= 1 and x.use_fake_user
                          and x not in (a.animation_data.action, copy.animation_data.action)], [])


class BakeAllJob(Session):
    """Bake All from the sidebar is a modal job: driven here with the stand-in window manager of test_addon_jobs
    (--background has no window), on the real scene and the real pipeline."""

    def flow(self):
        class Op(self.ops_links._BakeAllFlow):
            edited_track = 'ASK'
            _interactive = True

            def __init__(self):
                self.reports = []

            def report(self, kind, message):
                self.reports.append((set(kind), message))
        op = Op()
        ctx = fakes.fake_context()
        ctx.scene = self.scene
        return op, ctx

    def setUp(self):
        super().setUp()
        self.a, self.b = fixtures.training_armature("Ada"), fixtures.training_armature("Bo")
        self.link(self.a, self.sound("One"))
        self.link(self.b, self.sound("Two", start=400, channel=2))

    def test_escape_cancels_and_bakes_nothing(self):
        op, ctx = self.flow()
        self.assertEqual(op._start(ctx), {'RUNNING_MODAL'})
        self.assertEqual(op.modal(ctx, fakes.ESC), {'RUNNING_MODAL'})
        self.assertEqual(fakes.pump(op, ctx, limit=60.0), {'CANCELLED'})
        self.assertIn("cancelled", op.reports[-1][1])
        self.assertEqual(self.own_actions(), [])
        self.assertEqual(ctx.window_manager.timers, 0)

    def test_progress_then_both_baked(self):
        op, ctx = self.flow()
        self.assertEqual(op._start(ctx), {'RUNNING_MODAL'})
        self.assertEqual(fakes.pump(op, ctx, limit=120.0), {'FINISHED'})
        self.assertEqual(self.own_actions(), ["Ada: One", "Bo: Two"])
        self.assertIn("baked 2 of 2 links", op.reports[-1][1])
        self.assertTrue(any(isinstance(p, int) and 0 < p < 100 for p in ctx.window_manager.progress))
        self.assertTrue(any(s and "Esc to cancel" in s for s in ctx.workspace.status))


class Recorder:
    """Stands in for a UILayout and logs what a panel draws, in order."""

    def __init__(self, log=None):
        self.__dict__["log"] = [] if log is None else log

    def __setattr__(self, key, value):
        self.__dict__[key] = value

    def _child(self, *args, **kw):
        return Recorder(self.log)
    row = column = box = split = column_flow = grid_flow = _child

    def label(self, text="", icon='NONE', **kw):
        self.log.append(("label", text))

    def operator(self, idname, text=None, icon='NONE', **kw):
        self.log.append(("operator", idname, text))
        return types.SimpleNamespace()

    def operator_menu_enum(self, idname, prop, text=None, icon='NONE', **kw):
        self.log.append(("operator", idname, text))

    def prop(self, data, name, text=None, **kw):
        self.log.append(("prop", name, data.bl_rna.properties[name].name if text is None else text))

    def prop_search(self, data, name, *args, text=None, **kw):
        self.prop(data, name, text)

    def prop_enum(self, data, name, value, **kw):
        self.log.append(("prop", name, value))

    def template_list(self, *args, **kw):
        self.log.append(("list", args[0]))


class Panel(Session):
    def draw(self, cls):
        rec = Recorder()
        cls.draw(types.SimpleNamespace(layout=rec), bpy.context)
        return rec.log

    def test_workflow_first_then_closed_sub_panels(self):
        panels = self.panels
        for main in (panels.COVERBAL_PT_view3d, panels.COVERBAL_PT_sequencer):
            subs = [p for p in panels.SUB_PANELS if p.bl_parent_id == main.bl_idname]
            self.assertIn("Bone Map", [p.bl_label for p in subs])
            self.assertIn("Scene Options", [p.bl_label for p in subs])
            for p in subs:
                self.assertIn('DEFAULT_CLOSED', p.bl_options, p.bl_label)
                self.assertEqual(p.bl_space_type, main.bl_space_type)
            self.assertLess(panels.CLASSES.index(main), min(panels.CLASSES.index(p) for p in subs))
        self.assertIn("BVH Motion", [p.bl_label for p in panels.SUB_PANELS
                                     if p.bl_parent_id == "COVERBAL_PT_view3d"])

        obj = fixtures.training_armature("Ada")
        log = self.draw(panels.COVERBAL_PT_view3d)  # no link yet: the first-use hint
        self.assertEqual(next(e for e in log if e[0] != "label"), ("list", "COVERBAL_UL_links"))
        self.assertTrue(any(e[0] == "label" and e[1].startswith("Start here") for e in log))
        self.assertFalse(bpy.ops.coverbal.link_strip.poll())
        self.sound()
        self.assertTrue(bpy.ops.coverbal.link_strip.poll())  # + turns on as soon as a sound strip exists
        self.link(obj, self.compat.sound_strips(self.scene)[0])
        log = self.draw(panels.COVERBAL_PT_view3d)
        ops = [e[1] for e in log if e[0] == "operator"]
        self.assertEqual(ops, ["coverbal.link_strip", "coverbal.unlink_strip", "coverbal.pick_model",
                               "coverbal.bake_gestures", "coverbal.resynthesize", "coverbal.bake_all",
                               "coverbal.add_gesture_span", "coverbal.live_gestures"])
        props = [e[1] for e in log if e[0] == "prop"]
        self.assertEqual(props[:2], ["armature", "strip"])
        self.assertNotIn("bake_mode", props)        # scene options live in their own sub-panel
        self.assertNotIn("target", props)           # so does the bone map
        # Whether the texts fit the sidebar is measured on what Blender draws: test_addon_gui.py.
        bone_map = self.draw(next(p for p in panels.SUB_PANELS if p.bl_idname == "COVERBAL_PT_view3d_bone_map"))
        if len(obj.coverbal.bone_map):
            self.assertIn(("list", "COVERBAL_UL_bone_map"), bone_map)
            self.assertIn("target", [e[1] for e in bone_map if e[0] == "prop"])  # the selected row's bone
        else:
            self.assertTrue(any(e[0] == "label" and e[1].startswith("Empty") for e in bone_map), bone_map)

    def test_list_rows_tell_characters_and_joints_apart(self):
        """A link's row: the character first with its state as the icon, its strip second; a bone-map row: the
        joint's short name, then its bone or 'not driven'."""
        panels = self.panels
        obj = fixtures.training_armature("Ada")
        link = self.link(obj, self.sound())

        def row(ul, item):
            rec = Recorder()
            ul.draw_item(None, bpy.context, rec, None, item, 'NONE', None, "")
            return rec.log
        self.assertEqual(row(panels.COVERBAL_UL_links, link), [("label", "Ada"), ("label", link.strip)])
        settings = obj.coverbal
        settings.bone_map.clear()
        mapped, unmapped = settings.bone_map.add(), settings.bone_map.add()
        mapped.source, mapped.target = "RightForeArm", "forearm.R"
        unmapped.source = "LeftHand"
        self.assertEqual(row(panels.COVERBAL_UL_bone_map, mapped), [("label", "ForeArm R"), ("label", "forearm.R")])
        self.assertEqual(row(panels.COVERBAL_UL_bone_map, unmapped), [("label", "Hand L"), ("label", "not driven")])

    def test_preferences_open_the_docs_and_write_a_bug_report(self):
        """The add-on's preferences: its version and module, Documentation (the docs beside the add-on) and Copy
        Bug Report (clipboard and a file: versions, system, the scene's links, the last internal error)."""
        from coverbal.blender import jobs, preferences
        from coverbal.core import version
        log = Recorder()
        preferences.COVERBAL_AP_preferences.draw(types.SimpleNamespace(layout=log), bpy.context)
        self.assertEqual([e[1] for e in log.log if e[0] == "operator"], ["coverbal.open_docs", "coverbal.bug_report"])
        self.assertIn(("label", "Coverbal " + version.version_text()), log.log)
        docs = preferences.docs_path()
        self.assertTrue(docs is not None and docs.endswith(os.path.join("docs", "addon.md")), docs)
        self.link(fixtures.training_armature("Ada"), self.sound())
        with open(jobs.error_log_path(), "a") as fh:  # this run's own temporary folder (blender_tests/run.py)
            fh.write("---- 2026-01-01 00:00:00: Coverbal internal error while an older job\nold traceback\n")
            fh.write("---- 2026-01-02 00:00:00: Coverbal internal error while baking\nValueError: the last one\n")
        self.assertEqual(bpy.ops.coverbal.bug_report(), {'FINISHED'})
        with open(preferences.report_path(), encoding="utf-8") as fh:
            report = fh.read()
        self.assertIn("Coverbal: %s (" % version.version_text(), report)
        self.assertIn("Blender: %s, build " % bpy.app.version_string, report)
        from coverbal.core import diagnostics, native
        self.assertIn("Native module: %s (" % native.load().__version__, report)
        self.assertIn("Speech links: 1\n  Ada <- ", report)
        self.assertIn("model demo (bundled): Not baked yet", report)
        self.assertIn("ValueError: the last one", report)
        self.assertNotIn("old traceback", report)  # the last entry only
        self.assertEqual(diagnostics.last_log_entry(os.path.join(self.tmp, "none.log")), "")
        long_log = os.path.join(self.tmp, "long.log")
        with open(long_log, "w") as fh:
            fh.write("---- one\n" + "x" * 10000 + "\nend of it\n")
        entry = diagnostics.last_log_entry(long_log)
        self.assertTrue(entry.startswith("[... ") and entry.endswith("end of it"), entry[:80])
        self.assertLessEqual(len(entry), diagnostics.MAX_LOG_CHARS + 60)

    def test_redo_panel_says_edited_only_when_the_track_was(self):
        """The redo panel of Bake Gestures (the operator's draw) used to say "The gesture track was edited." after
        every bake; it says so, with the Keep / Replace choice, only when the bake found an edited track."""
        op_cls = self.ops_links.COVERBAL_OT_bake_gestures

        def redo_panel(**props):
            rec = Recorder()
            op_cls.draw(types.SimpleNamespace(layout=rec, **props), bpy.context)
            return rec.log
        untouched = redo_panel(track_was_edited=False, edited_track='ASK')
        self.assertFalse(any("edited" in str(e) for e in untouched), untouched)
        self.assertFalse(any(e[0] == "prop" for e in untouched), untouched)
        edited = redo_panel(track_was_edited=True, edited_track='KEEP')
        self.assertIn(("label", "The gesture track was edited."), edited)
        self.assertEqual([e[2] for e in edited if e[0] == "prop"], ['KEEP', 'REPLACE'])
        # What the bake itself records, from the track it found.
        obj = fixtures.training_armature("Ada")
        link = self.link(obj, self.sound())
        fake = types.SimpleNamespace(edited_track='ASK', track_was_edited=False)
        op_cls._plan(fake, bpy.context, link)
        self.assertFalse(fake.track_was_edited)
        self.assertEqual(bpy.ops.coverbal.bake_gestures(), {'FINISHED'})
        first = min(int(x.frame_final_start) for x in self.annotations.channel_spans(self.scene, link.track_channel))
        self.annotations.new_span(self.scene, link.track_channel, first - 3, first - 1)  # an edit
        fake = types.SimpleNamespace(edited_track='KEEP', track_was_edited=False)
        op_cls._plan(fake, bpy.context, link)
        self.assertTrue(fake.track_was_edited)

    def test_model_field_names_the_demo_and_the_picker_shows_models(self):
        """An empty Model field reads "Demo model (bundled)"; the picker lists .cvb files and opens in the models
        folder (or beside the link's own model); choosing the demo file empties the field again."""
        from coverbal.core import models
        link = self.link(fixtures.training_armature("Ada"), self.sound())
        log = self.draw(self.panels.COVERBAL_PT_view3d)
        self.assertIn(("label", self.panels.DEMO_MODEL_LABEL), log)
        self.assertIn(("operator", "coverbal.pick_model", ""), log)
        picker = self.ops_links.COVERBAL_OT_pick_model
        self.assertEqual(bpy.ops.coverbal.pick_model.get_rna_type().properties["filter_glob"].default, "*.cvb")
        self.assertEqual(picker.start_path(link), os.path.join(models.MODELS_DIR, ""))
        mine = os.path.join(self.tmp, "mine.cvb")
        shutil.copy(models.demo_model_path(), mine)
        self.assertEqual(bpy.ops.coverbal.pick_model(filepath=mine), {'FINISHED'})
        self.assertEqual(link.model_path, mine)
        self.assertEqual(picker.start_path(link), mine)
        log = self.draw(self.panels.COVERBAL_PT_view3d)
        self.assertNotIn(("label", self.panels.DEMO_MODEL_LABEL), log)
        self.assertIn(("operator", "coverbal.use_demo_model", ""), log)
        with self.assertRaises(RuntimeError):
            bpy.ops.coverbal.pick_model(filepath=os.path.join(self.tmp, "nope.cvb"))
        self.assertEqual(link.model_path, mine)  # a failed pick changes nothing
        self.assertEqual(bpy.ops.coverbal.pick_model(filepath=models.demo_model_path()), {'FINISHED'})
        self.assertEqual(link.model_path, "")
        link.model_path = mine
        self.assertEqual(bpy.ops.coverbal.use_demo_model(), {'FINISHED'})
        self.assertEqual(link.model_path, "")

    def test_redo_panel_hides_the_link_index(self):
        for op in (bpy.ops.coverbal.bake_gestures, bpy.ops.coverbal.resynthesize,
                   bpy.ops.coverbal.add_gesture_span, bpy.ops.coverbal.live_gestures):
            self.assertTrue(op.get_rna_type().properties["link_index"].is_hidden, op)


if __name__ == "__main__":
    support.run([ArtistSession, TrackEditing, Characters, BakeAllJob, Panel])

# SPDX-License-Identifier: GPL-3.0-or-later
"""Long work off the UI thread: core.jobs.Job (progress, cancel, errors) and the modal runner's control
flow (timer events update progress, Esc cancels, the result is applied on the main thread).

--background has no window, so the modal path is driven with a stand-in window manager and events; the
synchronous path (what --background and scripts use) is covered by every bake test.
"""
import os
import sys
import tempfile
import threading
import time
import types
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blender_test_support as support  # noqa: E402

import bpy  # noqa: E402,F401  (Blender must be the interpreter)

from coverbal.blender.jobs import JobOperatorMixin  # noqa: E402
from coverbal.core import native, pipeline  # noqa: E402
from coverbal.core.jobs import Job, JobCancelled  # noqa: E402


def setUpModule():
    import coverbal
    coverbal.register()  # for the operators' polls


def tearDownModule():
    import coverbal
    coverbal.unregister()


class FakeArea:
    def __init__(self, kind):
        self.type, self.redraws = kind, 0

    def tag_redraw(self):
        self.redraws += 1


class FakeWindowManager:
    def __init__(self):
        self.progress = []
        self.timers = 0
        self.handlers = []
        self.areas = [FakeArea('VIEW_3D'), FakeArea('STATUSBAR')]
        self.windows = [types.SimpleNamespace(screen=types.SimpleNamespace(areas=self.areas))]

    def event_timer_add(self, seconds, window=None):
        self.timers += 1
        return object()

    def event_timer_remove(self, timer):
        self.timers -= 1

    def progress_begin(self, a, b):
        self.progress.append("begin")

    def progress_update(self, value):
        self.progress.append(value)

    def progress_end(self):
        self.progress.append("end")

    def modal_handler_add(self, op):
        self.handlers.append(op)


class FakeWorkspace:
    def __init__(self):
        self.status = []

    def status_text_set(self, text):
        self.status.append(text)


class FakeOperator(JobOperatorMixin):
    def __init__(self):
        self.reports = []

    def report(self, kind, message):
        self.reports.append((set(kind), message))


def fake_context():
    return types.SimpleNamespace(window=object(), window_manager=FakeWindowManager(), workspace=FakeWorkspace())


TIMER = types.SimpleNamespace(type='TIMER')
ESC = types.SimpleNamespace(type='ESC')


def pump(op, ctx, limit=60.0):
    """Sends timer events until the modal operator finishes; returns its last result."""
    end = time.monotonic() + limit
    while time.monotonic() < end:
        r = op.modal(ctx, TIMER)
        if r != {'RUNNING_MODAL'}:
            return r
        time.sleep(0.01)
    raise AssertionError("modal job did not finish")


class Jobs(unittest.TestCase):
    def test_result_and_progress(self):
        seen = []

        def work(progress):
            for i in range(5):
                self.assertTrue(progress(i / 5, "step %d" % i))
            seen.append(threading.current_thread().name)
            return 42

        job = Job(work, "t").start()
        job.wait(60)
        self.assertTrue(job.done)
        self.assertEqual(job.result, 42)
        self.assertIsNone(job.error)
        self.assertEqual(seen, ["coverbal-t"])  # ran on the worker thread

    def test_cancel_stops_python_work(self):
        started = threading.Event()

        def work(progress):
            started.set()
            deadline = time.monotonic() + 60.0  # a broken cancel fails the test instead of hanging it
            while progress(0.5, "looping"):
                if time.monotonic() > deadline:
                    raise AssertionError("the cancel never reached the work")
                time.sleep(0.001)
            raise JobCancelled("stopped")

        job = Job(work).start()
        self.assertTrue(started.wait(60))
        job.cancel()
        job.wait(60)
        self.assertTrue(job.cancelled)
        self.assertIsNone(job.error)

    def test_cancel_reaches_native_work(self):
        # The progress callback's False becomes the native module's Cancelled exception.
        path = support.shared("zeggs/001_Neutral_0.bvh")
        if path is None:
            self.skipTest("shared data absent: zeggs/001_Neutral_0.bvh")
        job = Job(lambda progress: pipeline.source_motion_from_bvh(path, fps=30, progress=progress))
        job.cancel()
        job.run_here()
        self.assertTrue(job.cancelled)
        with self.assertRaises(native.load().Cancelled):
            pipeline.source_motion_from_bvh(path, progress=lambda f, s: False)

    def test_errors_are_kept_for_the_main_thread(self):
        job = Job(lambda progress: 1 / 0).start()
        job.wait(60)
        self.assertIsInstance(job.error, ZeroDivisionError)


class ModalRunner(unittest.TestCase):
    def test_modal_success_applies_result_on_main_thread(self):
        op, ctx = FakeOperator(), fake_context()
        release, reported = threading.Event(), threading.Event()
        applied = []

        def work(progress):
            progress(0.25, "working")
            reported.set()
            release.wait(60)
            return "motion"

        def finish(context, result):
            applied.append((result, threading.current_thread() is threading.main_thread()))
            return {'FINISHED'}

        self.assertEqual(op.run_job(ctx, work, finish, "m", modal=True), {'RUNNING_MODAL'})
        self.assertEqual(ctx.window_manager.handlers, [op])
        self.assertTrue(reported.wait(60))  # the worker has reported its progress (no guess at how long it takes)
        self.assertEqual(op.modal(ctx, TIMER), {'RUNNING_MODAL'})
        self.assertIn(25, ctx.window_manager.progress)
        self.assertIn("Esc to cancel", ctx.workspace.status[-1])
        self.assertEqual(op.modal(ctx, types.SimpleNamespace(type='MOUSEMOVE')), {'PASS_THROUGH'})
        release.set()
        self.assertEqual(pump(op, ctx), {'FINISHED'})
        self.assertEqual(applied, [("motion", True)])
        self.assertEqual(ctx.window_manager.timers, 0)
        self.assertEqual(ctx.window_manager.progress[-1], "end")
        self.assertIsNone(ctx.workspace.status[-1])

    def test_one_job_at_a_time(self):
        """While a modal job runs, every Coverbal job button is greyed with the reason (a triple click used to run
        three bakes, three undo steps); they come back when it ends."""
        from coverbal.blender import jobs
        arm = bpy.data.objects.new("Rig", bpy.data.armatures.new("Rig"))
        bpy.context.scene.collection.objects.link(arm)
        bpy.context.view_layer.objects.active = arm
        ready = ("bake_bvh", "auto_bone_map", "train_model")
        for name in ready:
            self.assertTrue(getattr(bpy.ops.coverbal, name).poll(), name)
        op, ctx = FakeOperator(), fake_context()
        op.bl_label = "Bake Gestures"
        release = threading.Event()
        op.run_job(ctx, lambda progress: release.wait(60), lambda c, r: {'FINISHED'}, "m", modal=True)
        self.assertEqual(jobs.busy(), "Bake Gestures")
        for name in ready + ("bake_gestures", "resynthesize", "bake_all", "add_gesture_span"):
            self.assertFalse(getattr(bpy.ops.coverbal, name).poll(), name)
        for name in ready:
            with self.assertRaises(RuntimeError) as e:
                getattr(bpy.ops.coverbal, name)()
            self.assertIn("Coverbal is busy: Bake Gestures is running (Esc cancels it)", str(e.exception))
        release.set()
        self.assertEqual(pump(op, ctx), {'FINISHED'})
        self.assertIsNone(jobs.busy())
        for name in ready:
            self.assertTrue(getattr(bpy.ops.coverbal, name).poll(), name)
        bpy.data.objects.remove(arm)

    def test_status_bar_speaks_the_artists_words_and_shows_the_result_at_once(self):
        from coverbal.core.jobs import artist_stage
        self.assertEqual(artist_stage("speech features: glottal source"), "reading speech")
        self.assertEqual(artist_stage("Ada (1 of 2): speech features: pitch and spectra"), "Ada (1 of 2): reading speech")
        self.assertEqual(artist_stage("labelling speech"), "choosing gestures")
        self.assertEqual(artist_stage("synthesis"), "choosing gestures")
        self.assertEqual(artist_stage("retargeting"), "writing keys")
        self.assertEqual(artist_stage("something new"), "something new")
        op, ctx = FakeOperator(), fake_context()
        reported, release = threading.Event(), threading.Event()

        def work(progress):
            progress(0.3, "speech features: glottal source")
            reported.set()
            release.wait(60)
            return 1

        op.run_job(ctx, work, lambda c, r: {'FINISHED'}, "m", modal=True)
        self.assertTrue(reported.wait(60))
        op.modal(ctx, TIMER)
        self.assertIn("Coverbal: reading speech (30%)", ctx.workspace.status[-1])
        self.assertEqual(ctx.window_manager.areas[1].redraws, 0)
        release.set()
        self.assertEqual(pump(op, ctx), {'FINISHED'})
        self.assertEqual(ctx.window_manager.areas[1].redraws, 1)  # the status bar shows the final report now

    def test_escape_cancels(self):
        op, ctx = FakeOperator(), fake_context()

        def work(progress):
            deadline = time.monotonic() + 60.0
            while progress(0.1, "long"):
                if time.monotonic() > deadline:
                    raise AssertionError("Esc never reached the work")
                time.sleep(0.005)
            raise JobCancelled()

        op.run_job(ctx, work, lambda c, r: {'FINISHED'}, "m", modal=True)
        self.assertEqual(op.modal(ctx, ESC), {'RUNNING_MODAL'})
        self.assertEqual(pump(op, ctx), {'CANCELLED'})
        self.assertIn("cancelled", op.reports[-1][1])
        self.assertEqual(ctx.window_manager.timers, 0)

    def test_background_runs_synchronously_with_printed_progress(self):
        op = FakeOperator()
        ctx = types.SimpleNamespace(window=None)
        lines = []
        out = sys.stdout

        class Capture:
            def write(self, s):
                lines.append(s)

            def flush(self):
                pass

        sys.stdout = Capture()
        try:
            r = op.run_job(ctx, lambda p: (p(0.5, "half"), 7)[1], lambda c, res: {'FINISHED'} if res == 7 else {}, "b",
                           modal=True)
        finally:
            sys.stdout = out
        self.assertEqual(r, {'FINISHED'})
        self.assertIn("Coverbal:  50% half", "".join(lines))


if __name__ == "__main__":
    support.run([Jobs, ModalRunner])

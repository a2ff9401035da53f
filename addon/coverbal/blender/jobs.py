# SPDX-License-Identifier: GPL-3.0-or-later
"""Runs a core.jobs.Job from an operator: modal + timer with a window (UI stays responsive, Esc cancels,
progress in the status bar), synchronously with printed progress in --background or from scripts.

A failure, in the worker or while finish() applies the result, ends in an operator report, never in a
traceback on the console: errors meant for the artist are reported as they are (job_failed), anything else is
a bug and reported by report_internal_error, with the traceback in a log file the report names."""
import os
import tempfile
import time
import traceback

from ..core.jobs import Job, artist_stage
from . import compat

TIMER_SECONDS = 0.1
ERROR_LOG_NAME = "coverbal-errors.log"

# The modal job running now (its operator's label), or None: one at a time, so a double click cannot start two
# bakes (or two undo steps) and a second job cannot edit what the first is about to write.
_running = [None]


def busy():
    """The label of the Coverbal job running in the background, or None."""
    return _running[0]


def refuse_while_busy(cls):
    """For an operator's poll: False, with the reason as its tooltip, while a Coverbal job runs."""
    if _running[0] is None:
        return False
    compat.set_poll_message(cls, "Coverbal is busy: %s is running (Esc cancels it)" % _running[0])
    return True


def error_log_path():
    """Where report_internal_error writes tracebacks: the system's temporary folder (TMPDIR)."""
    return os.path.join(tempfile.gettempdir(), ERROR_LOG_NAME)


def report_internal_error(op, error, what):
    """Reports an unexpected exception (a bug, not the artist's doing) as one ERROR line naming it and the log
    file holding its traceback; returns {'CANCELLED'}."""
    path = error_log_path()
    try:
        with open(path, "a") as fh:
            fh.write("---- %s: Coverbal internal error while %s\n" % (time.strftime("%Y-%m-%d %H:%M:%S"), what))
            fh.write("".join(traceback.format_exception(type(error), error, error.__traceback__)))
        where = "details in %s" % path
    except OSError as e:
        where = "the details could not be written to %s: %s" % (path, e)
    op.report({'ERROR'}, "Coverbal: internal error while %s: %s: %s (%s)"
              % (what, type(error).__name__, error, where))
    return {'CANCELLED'}


def _print_progress():
    last = [-1]

    def progress(fraction, stage):
        step = int(fraction * 10)
        if step != last[0]:
            last[0] = step
            print("Coverbal: %3d%% %s" % (int(fraction * 100), stage), flush=True)
    return progress


def _redraw_status_bars(context):
    wm = context.window_manager
    for window in getattr(wm, "windows", ()):
        for area in window.screen.areas:
            if area.type in ('STATUSBAR', 'INFO'):
                area.tag_redraw()


class JobOperatorMixin:
    """Subclasses call self.run_job(context, work, finish, name, modal=...) from execute/invoke.

    work(progress) runs on a worker thread (no bpy inside!) and returns a result; finish(context, result)
    runs on the main thread and returns the operator's result set. Exceptions from work are passed to
    self.job_failed(context, error) (default: report and cancel)."""
    _job = None
    _timer = None
    _finish = None

    def run_job(self, context, work, finish, name, modal=False):
        if not modal or context.window is None:  # --background has no window
            printer = _print_progress()
            job = Job(lambda progress: work(lambda f, s="": (printer(f, s), progress(f, s))[1]), name)
            job.run_here()
            return self._conclude(context, job, finish)
        self._job = Job(work, name).start()
        self._finish = finish
        _running[0] = getattr(self, "bl_label", name)
        wm = context.window_manager
        self._timer = wm.event_timer_add(TIMER_SECONDS, window=context.window)
        wm.progress_begin(0, 100)
        wm.modal_handler_add(self)
        return {'RUNNING_MODAL'}

    def modal(self, context, event):
        if event.type == 'ESC':
            self._job.cancel()
            return {'RUNNING_MODAL'}
        if event.type != 'TIMER':
            return {'PASS_THROUGH'}
        fraction, stage = self._job.snapshot()
        context.window_manager.progress_update(int(fraction * 100))
        if context.workspace is not None:
            context.workspace.status_text_set("Coverbal: %s (%d%%) - Esc to cancel" % (artist_stage(stage),
                                                                                         int(fraction * 100)))
        if not self._job.done:
            return {'RUNNING_MODAL'}
        self._cleanup(context)
        result = self._conclude(context, self._job, self._finish)
        _redraw_status_bars(context)  # the job's last report shows now, not at the next redraw
        return result

    def cancel(self, context):  # Blender calls this when the modal operator is aborted (file load, quit)
        if self._job is not None:
            self._job.cancel()
            self._job.wait(5.0)
        self._cleanup(context)

    def _cleanup(self, context):
        wm = context.window_manager
        _running[0] = None
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
            wm.progress_end()
            if context.workspace is not None:
                context.workspace.status_text_set(None)

    def _conclude(self, context, job, finish):
        if job.cancelled:
            self.report({'WARNING'}, "Coverbal: cancelled")
            return {'CANCELLED'}
        if job.error is not None:
            return self.job_failed(context, job.error)
        try:
            return finish(context, job.result)
        except Exception as e:  # finish writes all or nothing (bake.write_action); say what went wrong
            return self.job_failed(context, e)

    def job_failed(self, context, error):
        self.report({'ERROR'}, "Coverbal: %s" % error)
        return {'CANCELLED'}

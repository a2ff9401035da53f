# SPDX-License-Identifier: GPL-3.0-or-later
"""Long work on a worker thread, polled by the UI (blender/jobs.py drives it from a modal timer).

The work function receives ``progress(fraction, stage) -> bool``; it returns False once cancel() was
called, which the native module turns into a Cancelled exception and Python code into JobCancelled.
Only the worker touches the work's data; the UI reads fraction/stage/state and, when done, result/error.
No bpy here: bpy must only be used on the main thread.
"""
import threading
import time


class JobCancelled(Exception):
    pass


# What the artist reads in the status bar while a job runs, for the stages the core and the pipeline report
# (the log and --background keep the core's own names). First match wins; a stage not listed is shown as it is.
ARTIST_STAGES = (
    (("loading model",), "loading the model"),
    (("speech features", "reading audio", "decoding audio", "glottal", "pitch"), "reading speech"),
    (("labelling speech", "synthesis", "segments", "transitions"), "choosing gestures"),
    (("decoding poses",), "making the poses"),
    (("retargeting", "writing", "keys"), "writing keys"),
    (("reading ", "takes read"), "reading the takes"),
)


def artist_stage(stage):
    """The artist's words for a progress stage ("Ada (1 of 2): speech features: pitch" -> "Ada (1 of 2): reading
    speech"): a prefix before the core's stage (a link's name in Bake All) is kept."""
    for keys, words in ARTIST_STAGES:
        for key in keys:
            at = stage.find(key)
            if at >= 0:
                head = stage[:at]
                return head + words if head.endswith(": ") else words
    return stage


class Job:
    def __init__(self, work, name="job"):
        self.name = name
        self._work = work
        self._cancel = threading.Event()
        self._finished = threading.Event()
        self._lock = threading.Lock()
        self.fraction = 0.0
        self.stage = "starting"
        self.result = None
        self.error = None       # the exception the work raised, if any
        self.cancelled = False
        self._thread = None
        self.started = None

    def progress(self, fraction, stage=""):
        with self._lock:
            self.fraction = max(0.0, min(1.0, float(fraction)))
            if stage:
                self.stage = stage
        return not self._cancel.is_set()

    def check_cancel(self):
        """For Python work between progress calls."""
        if self._cancel.is_set():
            raise JobCancelled("cancelled during: " + self.stage)

    def _run(self):
        try:
            self.result = self._work(self.progress)
        except BaseException as e:  # reported on the main thread; a Cancelled from C++ lands here too
            if self._cancel.is_set():
                self.cancelled = True
            else:
                self.error = e
        with self._lock:
            self.fraction = 1.0
        self._finished.set()

    def start(self):
        self.started = time.monotonic()
        self._thread = threading.Thread(target=self._run, name="coverbal-" + self.name, daemon=True)
        self._thread.start()
        return self

    def run_here(self):
        """Runs synchronously (``--background``, tests): same outcome fields as start()+wait()."""
        self.started = time.monotonic()
        self._run()
        return self

    def cancel(self):
        self._cancel.set()

    @property
    def done(self):
        """True once the work returned or raised (result/error/cancelled are then final)."""
        return self._finished.is_set()

    def wait(self, timeout=None):
        return self._finished.wait(timeout)

    def snapshot(self):
        with self._lock:
            return self.fraction, self.stage

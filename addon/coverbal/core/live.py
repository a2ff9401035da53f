# SPDX-License-Identifier: GPL-3.0-or-later
"""Live gestures without bpy: speech fed to the core's live session (``_coverbal.StreamSession``,
native/stream/session.h) on a worker thread as it is spoken, and the poses that come out retargeted onto a rig.

The speech comes from a source, 10 ms at a time: ``SampleSource`` a recording (a sound strip's samples) spoken as if
live, each chunk once it would have been spoken (real time: what an artist sees while the speech plays) or as fast as
the session computes (tests, recording a take without waiting); ``DeviceSource`` a sound device (a microphone,
``_coverbal.SoundInput``, native/device/sound_input.h), whose chunks come as they are spoken. ``LiveStream`` pushes
them; the session and the device release the GIL, so Blender stays responsive. Poses queue up until ``drain()`` takes
them (Blender's timer, on the main thread).
``LivePoser`` retargets pose vectors onto a target skeleton exactly as a bake does (core/retarget.py), except that
Face Forward is off: a stream's pose vectors carry no heading, and a heading measured per chunk would wobble.
"""
import dataclasses
import threading
import time

import numpy as np

from . import native, pipeline, retarget

CHUNK_S = 0.01  # what a sound device delivers at a time


class LiveError(RuntimeError):
    """The live session failed on its thread (the message names the problem)."""


class SampleSource:
    """A recording spoken as if live: its samples in chunks of CHUNK_S, each once it would have been spoken (`pace`,
    on `clock`) or at once."""

    def __init__(self, samples, sample_rate, pace=True, clock=time.monotonic):
        self._samples = np.ascontiguousarray(samples, dtype=np.float32)
        self.rate = float(sample_rate)
        self._pace = pace
        self._clock = clock
        self.name = "recording"
        self.duration_s = len(self._samples) / self.rate
        self.warnings = []

    def chunks(self, stop):
        """The chunks until the recording ends or `stop` (a threading.Event) is set; a paced wait wakes on it."""
        chunk = max(1, int(round(CHUNK_S * self.rate)))
        start = self._clock()
        for i in range(0, len(self._samples), chunk):
            if self._pace:  # the chunk is pushed once it would have been spoken
                wait = start + (i + chunk) / self.rate - self._clock()
                if wait > 0 and stop.wait(wait):
                    return
            if stop.is_set():
                return
            yield self._samples[i:i + chunk]

    def close(self):
        pass


class DeviceSource:
    """A sound device (a microphone) read CHUNK_S at a time: each chunk comes once it has been spoken. Opened here,
    on the caller's thread, so that a missing device or PortAudio is reported before anything starts: at the first
    of `rates` the device takes (the model's analysis rate first: no conversion), mono. `seconds` > 0 ends the input
    after so much speech; else it runs until stopped."""

    def __init__(self, name="", rates=(16000.0, 48000.0, 44100.0), seconds=0.0):
        cb = native.load()
        first_error = None
        self._input = None
        for rate in rates:
            try:
                self._input = cb.SoundInput(name, float(rate), 1)
                break
            except RuntimeError as e:  # PortAudio missing (saying what to install) or unable to start
                raise LiveError(str(e)) from e
            except ValueError as e:  # InputError: no such device (the same for every rate), or not at this rate
                first_error = first_error or e
                if "no such input device" in str(e) or "no default input device" in str(e):
                    break
        if self._input is None:  # the message names the device and lists those there are
            raise LiveError(str(first_error)) from first_error
        self.rate = float(self._input.rate)
        self.name = self._input.name
        self.duration_s = float(seconds) if seconds > 0 else None
        self.warnings = []

    def chunks(self, stop):
        chunk = max(1, int(round(CHUNK_S * self.rate)))
        total = int(round(self.duration_s * self.rate)) if self.duration_s else None
        read = 0
        silent_said = False
        while not stop.is_set() and (total is None or read < total):
            n = chunk if total is None else min(chunk, total - read)
            samples = self._input.read(n)[:, 0]
            if not silent_said and self._input.silence_warning:  # said while it runs (LiveRun.new_source_warnings)
                self.warnings.append(self._input.silence_warning)
                silent_said = True
            yield samples
            read += n
        if self._input.overflows:
            self.warnings.append("the sound device '%s' dropped samples %d times (the computer was too busy to read "
                                 "it in time)" % (self.name, self._input.overflows))

    def close(self):
        self._input.close()


class LiveStream:
    def __init__(self, model, source, preset="default", fps=30.0, seed=0, gesture_amount=0.0):
        cb = native.load()
        self._session = cb.StreamSession(model, preset=preset, fps=float(fps), seed=int(seed),
                                         gesture_amount=float(gesture_amount))
        self.source = source
        self._lock = threading.Condition()
        self._parts = []
        self._stop = threading.Event()
        self._finished = False
        self._error = None
        self._thread = None
        self.latency_s = self._session.latency_s
        self.send_delay_s = self._session.send_delay_s  # the latency and the core's margin for compute
        # What the sound is delayed by: the send delay, and one chunk, since the clock here starts with the first
        # chunk's first sample and a chunk is pushed once its last has been spoken (a pose decided at a push's end).
        self.sound_delay_s = self.send_delay_s + CHUNK_S
        self.fps = float(fps)
        self.dimension = self._session.dimension

    @property
    def duration_s(self):
        """The source's length (None for a device that runs until stopped)."""
        return self.source.duration_s

    def start(self):
        self._thread = threading.Thread(target=self._run, name="coverbal-live", daemon=True)
        self._thread.start()

    def _run(self):
        try:
            for samples in self.source.chunks(self._stop):
                self._put(self._session.push(samples, self.source.rate))
            self._put(self._session.flush())
        except Exception as e:  # reported on the main thread by drain()
            with self._lock:
                self._error = e
        finally:
            with self._lock:
                self._finished = True
                self._lock.notify_all()

    def _put(self, part):
        if len(part["frames"]):
            with self._lock:
                self._parts.append(part)
                self._lock.notify_all()

    def wait(self, timeout=None):
        """Blocks until poses are waiting or the stream has finished (or `timeout` s passed); True if either."""
        with self._lock:
            return self._lock.wait_for(lambda: self._parts or self._finished, timeout)

    def drain(self):
        """(frames [n], poses [n][D], labels [n]) of everything since the last call; raises LiveError if the
        session failed."""
        with self._lock:
            parts, self._parts = self._parts, []
            error = self._error
        if error is not None:
            raise LiveError("live gestures stopped: %s" % error) from error
        if not parts:
            return (np.zeros(0, dtype=np.int64), np.zeros((0, self.dimension)), np.zeros(0, dtype=np.int32))
        return (np.concatenate([p["frames"] for p in parts]), np.concatenate([p["poses"] for p in parts]),
                np.concatenate([p["labels"] for p in parts]))

    @property
    def finished(self):
        with self._lock:
            return self._finished and not self._parts

    def stop(self):
        """Ends the input (a device read in progress returns within a chunk) and lets the source go."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self.source.close()


class LivePoser:
    """Pose vectors of `model` -> retargeted rotations on `target` (a RetargetResult per call)."""

    def __init__(self, model, target, bone_map, options=retarget.RetargetOptions()):
        self._model = model
        self._target = target
        self._bone_map = dict(bone_map)
        self.options = dataclasses.replace(options, face_forward=False, root_motion=False)

    def motion(self, poses, fps):
        """SourceMotion of pose vectors [n][D] at fps."""
        cb = native.load()
        return pipeline.source_motion_from_native(cb.motion_from_poses(self._model, np.asarray(poses, dtype=float),
                                                                       float(fps)))

    def pose(self, poses, fps):
        return retarget.retarget(self.motion(poses, fps), self._target, self._bone_map, self.options)

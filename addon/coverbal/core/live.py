# SPDX-License-Identifier: GPL-3.0-or-later
"""Live gestures without bpy: a sound's samples fed to the core's live session (``_coverbal.StreamSession``,
native/stream/session.h) on a worker thread as if spoken, and the poses that come out retargeted onto a rig.

``LiveStream`` pushes 10 ms at a time, paced by a clock (real time: what an artist sees while the speech plays) or
as fast as the session computes (tests, recording a take without waiting); the session releases the GIL, so Blender
stays responsive. Poses queue up until ``drain()`` takes them (Blender's timer, on the main thread).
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


class LiveStream:
    def __init__(self, model, samples, sample_rate, preset="default", fps=30.0, seed=0, gesture_amount=0.0, pace=True,
                 clock=time.monotonic):
        cb = native.load()
        self._session = cb.StreamSession(model, preset=preset, fps=float(fps), seed=int(seed),
                                         gesture_amount=float(gesture_amount))
        self._samples = np.ascontiguousarray(samples, dtype=np.float32)
        self._rate = float(sample_rate)
        self._pace = pace
        self._clock = clock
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
        return len(self._samples) / self._rate

    def start(self):
        self._thread = threading.Thread(target=self._run, name="coverbal-live", daemon=True)
        self._thread.start()

    def _run(self):
        try:
            chunk = max(1, int(round(CHUNK_S * self._rate)))
            start = self._clock()
            for i in range(0, len(self._samples), chunk):
                if self._pace:  # the chunk is pushed once it would have been spoken; Stop wakes the wait
                    wait = start + (i + chunk) / self._rate - self._clock()
                    if wait > 0 and self._stop.wait(wait):
                        break
                if self._stop.is_set():
                    break
                self._put(self._session.push(self._samples[i:i + chunk], self._rate))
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
        self._stop.set()
        if self._thread is not None:
            self._thread.join()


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

# SPDX-License-Identifier: GPL-3.0-or-later
"""The gesture / non-gesture track of a sound strip, shown as colour strips in the sequencer.

After a bake every gesture span becomes a COLOR strip in a free channel above the sound strip, tagged
with the custom property GESTURE_TAG = sound strip name (moving, cutting or duplicating a strip keeps the
tag). The artist edits the spans; read_gesture_track turns the channel back into per-frame labels (tagged
strips plus any colour strip the artist added in that channel), which Resynthesize will feed to the
synthesis instead of the speech model's labels.
"""
import numpy as np

from . import compat

GESTURE_TAG = "coverbal_gesture_of"
GESTURE_COLOR = (0.25, 0.75, 0.35)


def _runs(labels):
    """[(start, length)] of the runs of label 1 in labels [N]."""
    labels = np.asarray(labels).astype(bool)
    edges = np.diff(np.concatenate([[0], labels.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)
    return [(int(s), int(e - s)) for s, e in zip(starts, ends)]


def gesture_strips(scene, sound_name):
    return [s for s in compat.strips_all(scene) if s.get(GESTURE_TAG) == sound_name]


def _free_channel(scene, above, first, end, ignore):
    """Lowest channel > above with no strip (other than `ignore`) overlapping [first, end)."""
    busy = {}
    for s in compat.strips_all(scene):
        if s in ignore:
            continue
        if s.frame_final_start < end and s.frame_final_end > first:
            busy[s.channel] = True
    channel = above + 1
    while busy.get(channel):
        channel += 1
    return channel


def write_gesture_track(scene, sound_strip, labels, first_frame):
    """Replaces the gesture track of sound_strip: labels [N] (1 = gesture) for scene frames first_frame
    .. first_frame + N - 1. Returns the channel used."""
    old = gesture_strips(scene, sound_strip.name)
    channel = _free_channel(scene, sound_strip.channel, first_frame, first_frame + len(labels), old)
    strips = compat.top_strips(scene)
    for s in old:
        strips.remove(s)
    for k, (start, length) in enumerate(_runs(labels)):
        s = compat.new_color_strip(scene, "Gesture %s %d" % (sound_strip.name, k + 1), channel,
                                   first_frame + start, first_frame + start + length)
        s.color = GESTURE_COLOR
        s[GESTURE_TAG] = sound_strip.name
    return channel


def read_gesture_track(scene, sound_name, first_frame, count):
    """Per-frame labels [count] (int8, 1 = gesture) for scene frames first_frame .. first_frame + count - 1
    from the (possibly edited) gesture strips of sound_name."""
    tagged = gesture_strips(scene, sound_name)
    channels = {s.channel for s in tagged}
    spans = tagged + [s for s in compat.strips_all(scene)
                      if s.type == 'COLOR' and s.channel in channels and s not in tagged and not s.get(GESTURE_TAG)]
    labels = np.zeros(count, dtype=np.int8)
    for s in spans:
        if s.mute:
            continue
        a = max(0, int(s.frame_final_start) - first_frame)
        b = min(count, int(s.frame_final_end) - first_frame)
        if b > a:
            labels[a:b] = 1
    return labels

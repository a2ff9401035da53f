# SPDX-License-Identifier: GPL-3.0-or-later
"""The label track of a sound strip (gesture / non-gesture, or the levels of an activity model), shown as colour
strips in the sequencer.

After a bake every span of a non-zero label becomes a COLOR strip in a free channel above the sound strip, tagged
with the custom properties GESTURE_TAG = sound strip name and LABEL_TAG = the label (moving, cutting or
duplicating a strip keeps both). Label 0 (non-gesture, rest) is the gaps. The artist edits the spans;
read_gesture_track turns the channel back into per-frame labels (tagged strips plus any colour strip the artist
added in that channel, which count as label 1 unless given a LABEL_TAG), which Resynthesize feeds to the synthesis
instead of the speech model's labels. For a model with more levels, duplicate (Shift+D) a strip of the level wanted.
"""
import numpy as np

from . import compat

GESTURE_TAG = "coverbal_gesture_of"
LABEL_TAG = "coverbal_label"
GESTURE_COLOR = (0.25, 0.75, 0.35)
# Levels 1, 2, ...: green as before for label 1, then warmer for busier levels.
LEVEL_COLORS = [GESTURE_COLOR, (0.9, 0.55, 0.15), (0.85, 0.2, 0.2), (0.6, 0.3, 0.8)]


def _labelled_runs(labels):
    """[(start, length, label)] of the runs of equal non-zero labels in labels [N]."""
    labels = np.asarray(labels).astype(np.int64).reshape(-1)
    runs = []
    t = 0
    while t < len(labels):
        u = t
        while u < len(labels) and labels[u] == labels[t]:
            u += 1
        if labels[t] != 0:
            runs.append((t, u - t, int(labels[t])))
        t = u
    return runs


def level_color(label):
    return LEVEL_COLORS[(label - 1) % len(LEVEL_COLORS)]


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


def write_gesture_track(scene, sound_strip, labels, first_frame, label_names=None):
    """Replaces the label track of sound_strip: labels [N] (0 = non-gesture / rest, 1 = gesture or the levels of
    label_names) for scene frames first_frame .. first_frame + N - 1. Returns the channel used."""
    old = gesture_strips(scene, sound_strip.name)
    channel = _free_channel(scene, sound_strip.channel, first_frame, first_frame + len(labels), old)
    strips = compat.top_strips(scene)
    for s in old:
        strips.remove(s)
    for k, (start, length, label) in enumerate(_labelled_runs(labels)):
        name = "Gesture"
        if label_names and len(label_names) > 2 and label < len(label_names):
            name = label_names[label].capitalize()
        s = compat.new_color_strip(scene, "%s %s %d" % (name, sound_strip.name, k + 1), channel,
                                   first_frame + start, first_frame + start + length)
        s.color = level_color(label)
        s[GESTURE_TAG] = sound_strip.name
        s[LABEL_TAG] = label
    return channel


def read_gesture_track(scene, sound_name, first_frame, count):
    """Per-frame labels [count] (int8; 0 where no strip) for scene frames first_frame .. first_frame + count - 1
    from the (possibly edited) label strips of sound_name. Where strips overlap, the higher label wins."""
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
            labels[a:b] = np.maximum(labels[a:b], int(s.get(LABEL_TAG, 1)))
    return labels

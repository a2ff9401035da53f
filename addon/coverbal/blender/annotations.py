# SPDX-License-Identifier: GPL-3.0-or-later
"""The label track of a speech link (gesture / non-gesture, or the levels of an activity model), shown as strips
in a sequencer channel that belongs to the link (its *gesture track*, named "Gestures: <armature>").

**Spans that never render.** Blender renders the sequencer's picture instead of the 3D scene as soon as the
sequencer holds any strip that is not a sound strip, muted or not: colour strips in the track made F12, Render
Animation and a farm's render show green spans on black, and switching the sequencer off silenced the speech. So
the spans Coverbal writes are *sound strips* of one tiny silent sound packed into the file (SILENCE_NAME, volume 0,
extended past its second of content as Blender allows), coloured by their colour tag: the picture stays the 3D
scene, the soundtrack stays the speech, and the artist edits them like any strip (move, cut, duplicate, delete,
mute). A colour strip in the track (drawn by hand, or written by an earlier version) is a span too and is turned
into a sound span when the add-on next writes the track, loads or saves the file, or sees it appear (upkeep).
Where Blender has no audio (a build without audaspace, e.g. PyPI's bpy 4.2, which has no sound strips and so no
speech to link) spans stay colour strips.

A span's label is its LABEL_TAG custom property (Shift+D copies it), 1 on an untagged colour strip; a sound strip
in the track counts only with that tag (so an artist's own audio there is not a span). A muted span does not
count. Gaps are label 0 (non-gesture, rest), so an empty channel means "no gesture" explicitly. read_channel turns
the channel back into per-frame labels, which Resynthesize feeds to the synthesis instead of the speech model's.

Strips Coverbal writes also carry GESTURE_TAG (the sound strip's name, kept for files made by older versions) and
TRACK_TAG (the owning link's uid). channel_signature hashes what a channel holds (range, label, mute: the same for
a colour span and the sound span it becomes), so a link can tell whether the track still is what Coverbal wrote.
"""
import hashlib
import os
import tempfile
import wave

import bpy
import numpy as np

from . import compat

GESTURE_TAG = "coverbal_gesture_of"
TRACK_TAG = "coverbal_track"
LABEL_TAG = "coverbal_label"
SILENCE_KEY = "coverbal_silence"
SILENCE_NAME = "Coverbal gesture track (silent)"
GESTURE_COLOR = (0.25, 0.75, 0.35)
# Levels 1, 2, ...: green as before for label 1, then warmer for busier levels; sound spans show the colour tags
# of the same hues (Blender's default strip colours: 04 green, 02 orange, 01 red, 06 violet).
LEVEL_COLORS = [GESTURE_COLOR, (0.9, 0.55, 0.15), (0.85, 0.2, 0.2), (0.6, 0.3, 0.8)]
LEVEL_TAGS = ['COLOR_04', 'COLOR_02', 'COLOR_01', 'COLOR_06']
MAX_CHANNEL = 128
HAS_AUDIO = bool(getattr(bpy.app.build_options, "audaspace", True))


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


def level_tag(label):
    return LEVEL_TAGS[(label - 1) % len(LEVEL_TAGS)] if label > 0 else 'NONE'


def span_look(strip):
    """How a span shows its label: the colour tag of a sound span, the colour of a colour strip."""
    return strip.color_tag if strip.type == 'SOUND' else tuple(strip.color)


def strip_label(strip):
    """The label a span stands for (its LABEL_TAG, 1 on an untagged colour strip)."""
    try:
        return max(0, int(strip.get(LABEL_TAG, 1)))
    except (TypeError, ValueError):
        return 1


def is_span(strip):
    return strip.type == 'COLOR' or (strip.type == 'SOUND' and LABEL_TAG in strip)


def gesture_strips(scene, sound_name):
    """Strips tagged by Coverbal for a sound strip (any channel): how older versions found a track."""
    return [s for s in compat.strips_all(scene) if s.get(GESTURE_TAG) == sound_name]


def channel_spans(scene, channel):
    """Every span (is_span) on the top level of the sequencer in `channel`, sorted by start."""
    if channel <= 0 or scene.sequence_editor is None:
        return []
    return sorted((s for s in compat.top_strips(scene) if s.channel == channel and is_span(s)),
                  key=lambda s: (s.frame_final_start, s.frame_final_end))


def color_spans(scene, channel):
    """The colour strips among a channel's spans: what upgrade_channel turns into sound spans."""
    return [s for s in channel_spans(scene, channel) if s.type == 'COLOR']


def channel_signature(scene, channel):
    """Hash of the spans in a channel (start, end, label, muted): equal iff the track is unchanged."""
    spans = [(int(s.frame_final_start), int(s.frame_final_end), strip_label(s), bool(s.mute))
             for s in channel_spans(scene, channel)]
    return hashlib.sha1(repr(spans).encode()).hexdigest()[:16]


def channel_is_empty(scene, channel):
    return not any(s.channel == channel for s in compat.top_strips(scene)) if scene.sequence_editor else True


def free_channel(scene, above, taken=()):
    """Lowest channel > above holding no strip at all and not in `taken` (channels other links own), or 0."""
    used = {s.channel for s in compat.strips_all(scene)} | set(taken)
    for channel in range(max(1, above + 1), MAX_CHANNEL + 1):
        if channel not in used:
            return channel
    return 0


# ---- the silent sound the spans play ---------------------------------------------------------------------

_silence_path = []  # this session's silence WAV, written once


def _silence_file():
    """A WAV of one second of 8-bit silence at 100 Hz (144 bytes), written once per session into Blender's own
    temporary folder (bpy.app.tempdir, which Blender removes when it quits): Blender makes a sound strip only from
    a file, and a span extends past that second as far as it needs. The spans use the packed copy
    (silence_sound), not this file."""
    if _silence_path and os.path.isfile(_silence_path[0]):
        return _silence_path[0]
    folder = bpy.app.tempdir or tempfile.mkdtemp(prefix="coverbal-silence-")
    path = os.path.join(folder, "coverbal_silence.wav")
    with wave.open(path, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(1)
        w.setframerate(100)
        w.writeframes(b"\x80" * 100)
    _silence_path[:] = [path]
    return path


def silence_sound():
    """The file's silent sound (packed into the file, so it needs nothing beside it), or None before any span."""
    return next((sound for sound in bpy.data.sounds if sound.get(SILENCE_KEY)), None)


def _new_sound_span(scene, name, channel, first, end):
    """A silent sound strip covering [first, end) in `channel`: made in an empty channel (its first second could
    overlap a neighbour here), given the file's one silent sound, then stretched and moved into place."""
    s = compat.new_sound_strip(scene, name, _silence_file(), free_channel(scene, 0) or MAX_CHANNEL, first)
    made, shared = s.sound, silence_sound()
    if shared is None:  # the first span of the file: its sound becomes the shared one
        made.pack()
        made.name = SILENCE_NAME
        made[SILENCE_KEY] = 1
    else:
        s.sound = shared
        if made.users == 0:
            bpy.data.sounds.remove(made)
    s.volume = 0.0
    if hasattr(s, "show_waveform"):
        s.show_waveform = False
    s.frame_final_end = end
    s.channel = channel
    return s


def new_span(scene, channel, first, end, label=1, name="Gesture", tags=None):
    """A span for label over scene frames [first, end) in channel, tagged with `tags`: a silent sound strip (a
    colour strip where Blender has no audio)."""
    if HAS_AUDIO:
        s = _new_sound_span(scene, name, channel, int(first), int(end))
        s.color_tag = level_tag(label)
    else:
        s = compat.new_color_strip(scene, name, channel, int(first), int(end))
        s.color = level_color(label) if label > 0 else (0.5, 0.5, 0.5)
    s[LABEL_TAG] = int(label)
    for key, value in (tags or {}).items():
        s[key] = value
    return s


def upgrade_channel(scene, channel):
    """Turns the colour strips among the channel's spans into sound spans with the same range, label, mute, name
    and tags (channel_signature is unchanged); returns how many. Nothing changes where Blender has no audio, nor
    for a colour strip that overlaps another span (only scripts can make one; it still counts as a span)."""
    if not HAS_AUDIO:
        return 0
    spans = channel_spans(scene, channel)

    def overlaps(a):  # strips overlap only through Python: Blender would move such a sound span to another channel
        return any(b != a and b.frame_final_start < a.frame_final_end and a.frame_final_start < b.frame_final_end
                   for b in spans)
    olds = [s for s in spans if s.type == 'COLOR' and not overlaps(s)]
    strips = compat.top_strips(scene)
    for old in olds:
        first, end, label, mute = int(old.frame_final_start), int(old.frame_final_end), strip_label(old), old.mute
        name, tags = old.name, {k: old[k] for k in old.keys() if k != LABEL_TAG}
        selected = old.select
        strips.remove(old)
        new = new_span(scene, channel, first, end, label, name, tags)
        new.name = name  # the colour strip's name is free now
        new.mute = mute
        new.select = selected
    return len(olds)


def write_channel(scene, channel, labels, first_frame, label_names=None, tags=None, prefix=""):
    """Replaces every span of `channel` with the spans of labels [N] (0 = non-gesture / rest, 1 =
    gesture, or the levels of label_names) for scene frames first_frame .. first_frame + N - 1. Returns the
    new strips."""
    strips = compat.top_strips(scene)
    for s in channel_spans(scene, channel):
        strips.remove(s)
    out = []
    for k, (start, length, label) in enumerate(_labelled_runs(labels)):
        name = "Gesture"
        if label_names and len(label_names) > 2 and label < len(label_names):
            name = label_names[label].capitalize()
        out.append(new_span(scene, channel, first_frame + start, first_frame + start + length, label,
                            "%s %s%d" % (name, prefix, k + 1), tags))
    return out


def read_channel(scene, channel, first_frame, count):
    """Per-frame labels [count] (int8; 0 where no span) for scene frames first_frame .. first_frame + count - 1
    from every (unmuted) span of `channel`. Where spans overlap, the higher label wins."""
    labels = np.zeros(count, dtype=np.int8)
    for s in channel_spans(scene, channel):
        if s.mute:
            continue
        a = max(0, int(s.frame_final_start) - first_frame)
        b = min(count, int(s.frame_final_end) - first_frame)
        if b > a:
            labels[a:b] = np.maximum(labels[a:b], strip_label(s))
    return labels

# SPDX-License-Identifier: GPL-3.0-or-later
"""Speech links (armature + sound strip) and what belongs to them, with light use of bpy.

* **Identity.** A link has a `uid`. Its sound strip carries the custom property STRIP_UID_KEY and the link keeps
  the same value in `strip_uid`, so renaming (or moving) the strip keeps the link; the strip's name in `link.strip`
  is a fallback (links from older files) and is brought up to date by `sync`.
* **Gesture track.** Each link owns one sequencer channel (`link.track_channel`, named "Gestures: <armature>"
  where Blender has channel names); its silent sound strips (and any colour strip) are its spans (annotations.py,
  upkeep.py: why they are sound strips, so that the track never shows in a render). Two characters on one
  strip get two tracks. `link.track_signature` is the hash of the spans Coverbal last wrote: when the channel
  hashes differently the artist has edited the track, and Bake Gestures asks before replacing it.
* **Status** for the panel: no armature / strip missing / sound file missing / not baked / baked / out of date.

Functions named read-only here are safe in a panel's draw (no writes to ID data there).
"""
import os
import uuid

import bpy

from . import annotations, compat

STRIP_UID_KEY = "coverbal_strip_uid"


def new_uid():
    return uuid.uuid4().hex[:12]


def ensure_uid(link):
    if not link.uid:
        link.uid = new_uid()
    return link.uid


def strip_uid(strip):
    """The identity stamped on a sound strip, created on first use."""
    value = strip.get(STRIP_UID_KEY)
    if not value:
        value = strip[STRIP_UID_KEY] = new_uid()
    return value


def character_armature(obj):
    """The armature of the character `obj` belongs to: obj itself if it is an armature, else the armature its
    Armature modifier deforms it with, else an armature among its parents (a body mesh, or a prop parented to a
    bone). None if it is none of these. What the artist clicks is usually the body, not the armature."""
    if obj is None:
        return None
    if obj.type == 'ARMATURE':
        return obj
    for mod in getattr(obj, "modifiers", ()):
        if mod.type == 'ARMATURE' and mod.object is not None and mod.object.type == 'ARMATURE':
            return mod.object
    parent = obj.parent
    while parent is not None:
        if parent.type == 'ARMATURE':
            return parent
        parent = parent.parent
    return None


def find_strip(scene, link):
    """The link's sound strip (read-only): by strip identity first (a duplicated strip carries the same one:
    then the one with the link's name), then by the name stored on the link. None if gone."""
    if link.strip_uid:
        matches = [s for s in compat.strips_all(scene) if s.get(STRIP_UID_KEY) == link.strip_uid]
        if matches:
            return next((s for s in matches if s.name == link.strip), matches[0])
    return compat.find_strip(scene, link.strip) if link.strip else None


def bind(link, strip):
    """Points the link at strip (stamping the strip's identity) and records its current name."""
    ensure_uid(link)
    link.strip_uid = strip_uid(strip)
    if link.strip != strip.name:
        link.strip = strip.name


def rebind_by_name(scene, link):
    """After link.strip was set by name: bind to the strip of that name if it is another strip."""
    strip = compat.find_strip(scene, link.strip) if link.strip else None
    if strip is not None and strip.get(STRIP_UID_KEY) != link.strip_uid:
        link.strip_uid = strip_uid(strip)


def sync(scene, link):
    """Resolves the link's strip and brings the stored identity and name up to date (writes: not in draw).
    Returns the strip or None."""
    ensure_uid(link)
    strip = find_strip(scene, link)
    if strip is not None:
        bind(link, strip)
    return strip


def find_link(scene, uid):
    for i, link in enumerate(scene.coverbal.links):
        if link.uid == uid:
            return i, link
    return -1, None


# ---- sound file ---------------------------------------------------------------------------------------

def sound_path(strip):
    """Absolute path of a sound strip's file ('' when it has none)."""
    sound = getattr(strip, "sound", None)
    if sound is None or not sound.filepath:
        return ""
    return bpy.path.abspath(sound.filepath, library=sound.library)


def sound_problem(strip):
    """Why a strip's speech cannot be read (a short text for the panel and the reports), or None."""
    if strip.type != 'SOUND' or getattr(strip, "sound", None) is None:
        return "'%s' is not a sound strip with a sound file" % strip.name
    if strip.sound.packed_file is not None:
        return "'%s' uses packed audio; unpack it to a file first" % strip.name
    path = sound_path(strip)
    if not path or not os.path.isfile(path):
        return "sound file not found: %s" % (path or "(no path)")
    return None


# ---- gesture track ------------------------------------------------------------------------------------

def track_name(link):
    return "Gestures: %s" % (link.armature.name if link.armature else "(no armature)")


def _owned_channels(scene, except_link=None):
    return {l.track_channel for l in scene.coverbal.links if l != except_link and l.track_channel > 0}


def track_channel(scene, link):
    """The channel of the link's gesture track, read-only: link.track_channel, or for links from older files the
    channel holding the strips tagged with the strip's name (if no other link owns it), else 0."""
    if link.track_channel > 0:
        return link.track_channel
    if not link.strip:
        return 0
    owned = _owned_channels(scene, link)
    channels = sorted({s.channel for s in annotations.gesture_strips(scene, link.strip)} - owned)
    return channels[0] if channels else 0


def ensure_track_channel(scene, link, strip):
    """The link's track channel, allocated above the sound strip when it has none yet (a channel with no strips
    that no other link owns), and named after the armature. Writes."""
    channel = track_channel(scene, link)
    if channel <= 0:
        channel = annotations.free_channel(scene, strip.channel, _owned_channels(scene, link))
        if channel <= 0:
            raise ValueError("no free sequencer channel for the gesture track of '%s'" % strip.name)
    link.track_channel = channel
    compat.set_channel_name(scene, channel, track_name(link))
    return channel


def write_track(scene, link, strip, labels, first_frame, label_names=None):
    """Replaces the link's gesture track with labels (scene frames from first_frame) and records its signature."""
    channel = ensure_track_channel(scene, link, strip)
    annotations.write_channel(scene, channel, labels, first_frame, label_names,
                              tags={annotations.GESTURE_TAG: strip.name, annotations.TRACK_TAG: ensure_uid(link)},
                              prefix=(link.armature.name + " ") if link.armature else "")
    link.track_signature = annotations.channel_signature(scene, channel)
    return channel


def read_track(scene, link, first_frame, count):
    """Per-frame labels [count] from every span in the link's track (zeros if it has no track)."""
    return annotations.read_channel(scene, track_channel(scene, link), first_frame, count)


def has_track(scene, link):
    return track_channel(scene, link) > 0


def track_edited(scene, link):
    """True when the track differs from what Coverbal last wrote (spans added, removed, moved, cut, relabelled)."""
    channel = track_channel(scene, link)
    if channel <= 0 or not link.track_signature:
        return False
    return annotations.channel_signature(scene, channel) != link.track_signature


def placement_signature(strip):
    return "%d:%d:%d:%s" % (int(strip.frame_start), int(strip.frame_final_start), int(strip.frame_final_end),
                            sound_path(strip))


def mark_baked(scene, link, strip):
    link.baked_signature = placement_signature(strip)


def add_span(scene, link, strip, first, end, label=1):
    """A span the artist asked for, in the link's track; returns the new strip."""
    channel = ensure_track_channel(scene, link, strip)
    return annotations.new_span(scene, channel, first, end, label, "Gesture %s" % (link.armature.name
                                                                                   if link.armature else ""))


# ---- status -------------------------------------------------------------------------------------------

def status(scene, link):
    """(icon, text) for the panel, read-only: what is wrong first, then bake state."""
    if link.armature is None:
        return 'ERROR', "No armature"
    strip = find_strip(scene, link)
    if strip is None:
        return 'ERROR', "Strip '%s' missing" % link.strip if link.strip else "No strip"
    problem = sound_problem(strip)
    if problem:
        return 'ERROR', problem[0].upper() + problem[1:]
    if not link.baked_signature:
        return 'INFO', "Not baked yet"
    if link.baked_signature != placement_signature(strip):
        return 'FILE_REFRESH', "Out of date: strip moved"
    channel = track_channel(scene, link)
    current = annotations.channel_signature(scene, channel) if channel > 0 else ""
    if link.motion_signature and current != link.motion_signature:
        return 'GREASEPENCIL', "Track edited: Resynthesize"
    if track_edited(scene, link):
        return 'CHECKMARK', "Baked from your edited track"
    return 'CHECKMARK', "Baked"


# ---- actions ------------------------------------------------------------------------------------------

def action_name(obj, strip_name):
    """Our action's name says whose it is: '<armature>: <strip>'."""
    return "%s: %s" % (obj.name, strip_name)


def source_key(link):
    """What the link's actions are tagged with (bake.ACTION_SOURCE_KEY): the strip's identity, not its name."""
    return "strip:" + link.strip_uid if link.strip_uid else "strip:" + link.strip

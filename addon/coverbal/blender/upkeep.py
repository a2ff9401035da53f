# SPDX-License-Identifier: GPL-3.0-or-later
"""Keeps the file's links and gesture tracks in step with what the artist does in the sequencer, with handlers:

* **Tracks never render.** Colour strips in a link's track (written by an earlier Coverbal, or drawn there by
  hand) become silent sound spans (annotations.upgrade_channel): when a file is opened, before it is saved (so a
  farm renders the saved file right, with or without Coverbal installed), and, in a Blender with a window, just
  after one appears. The track's labels and its edited/baked state are unchanged.
* **Renamed strips.** A link follows its sound strip by identity (links.py); the name it shows in the sidebar's
  Speech field is brought up to date as soon as the strip is renamed, not at the next bake.

Changes seen in a depsgraph update are applied on a timer: handlers should not edit data while the depsgraph is
being evaluated.
"""
import bpy

from . import annotations, links

_scheduled = False


def upgrade_tracks(scenes=None):
    """Upgrades the tracks of every link of `scenes` (default: every scene); returns the number of spans."""
    count = 0
    for scene in (bpy.data.scenes if scenes is None else scenes):
        if scene.sequence_editor is None:
            continue
        for link in scene.coverbal.links:
            channel = links.track_channel(scene, link)
            if channel > 0:
                count += annotations.upgrade_channel(scene, channel)
    return count


def sync_strip_names(scenes=None):
    """Brings every link's stored strip name up to date with its (renamed) strip; returns how many changed."""
    changed = 0
    for scene in (bpy.data.scenes if scenes is None else scenes):
        for link in scene.coverbal.links:
            strip = links.find_strip(scene, link)
            if strip is not None and link.strip != strip.name:
                links.bind(link, strip)
                changed += 1
    return changed


def _needs_upkeep(scene):
    """Read-only: a link's strip was renamed, or its track holds a colour strip."""
    if scene.sequence_editor is None:
        return False
    for link in scene.coverbal.links:
        strip = links.find_strip(scene, link)
        if strip is not None and link.strip != strip.name:
            return True
        channel = links.track_channel(scene, link)
        if annotations.HAS_AUDIO and channel > 0 and annotations.color_spans(scene, channel):
            return True
    return False


def upkeep():
    """Every link's strip name, then every track (writes)."""
    sync_strip_names()
    upgrade_tracks()


def _upkeep_on_timer():
    global _scheduled
    _scheduled = False
    upkeep()
    return None  # once


@bpy.app.handlers.persistent
def _on_load(*_args):
    upkeep()


@bpy.app.handlers.persistent
def _on_save(*_args):
    upkeep()


@bpy.app.handlers.persistent
def _on_depsgraph_update(scene, depsgraph=None):
    global _scheduled
    if _scheduled or bpy.app.background or not _needs_upkeep(scene):
        return
    _scheduled = True
    bpy.app.timers.register(_upkeep_on_timer, first_interval=0.0)


HANDLERS = ((bpy.app.handlers.load_post, _on_load), (bpy.app.handlers.save_pre, _on_save),
            (bpy.app.handlers.depsgraph_update_post, _on_depsgraph_update))


def register():
    for handlers, fn in HANDLERS:
        if fn not in handlers:
            handlers.append(fn)


def unregister():
    global _scheduled
    for handlers, fn in HANDLERS:
        if fn in handlers:
            handlers.remove(fn)
    if bpy.app.timers.is_registered(_upkeep_on_timer):
        bpy.app.timers.unregister(_upkeep_on_timer)
    _scheduled = False

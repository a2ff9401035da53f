# SPDX-License-Identifier: GPL-3.0-or-later
"""Keeps every gesture track out of the render: colour strips in a link's track (written by an earlier Coverbal,
or drawn there by hand) become silent sound spans (annotations.upgrade_channel) when a file is opened, before it
is saved (so a farm renders the saved file right, with or without Coverbal installed), and, in an interactive
Blender, just after one appears (a depsgraph update schedules the change on a timer: handlers should not edit
data while the depsgraph is being evaluated). The track's labels and its edited/baked state are unchanged.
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


def _has_color_spans(scene):
    if scene.sequence_editor is None:
        return False
    return any(annotations.color_spans(scene, links.track_channel(scene, link)) for link in scene.coverbal.links
               if links.track_channel(scene, link) > 0)


def _upgrade_on_timer():
    global _scheduled
    _scheduled = False
    upgrade_tracks()
    return None  # once


@bpy.app.handlers.persistent
def _on_load(*_args):
    upgrade_tracks()


@bpy.app.handlers.persistent
def _on_save(*_args):
    upgrade_tracks()


@bpy.app.handlers.persistent
def _on_depsgraph_update(scene, depsgraph=None):
    global _scheduled
    if _scheduled or bpy.app.background or not annotations.HAS_AUDIO or not _has_color_spans(scene):
        return
    _scheduled = True
    bpy.app.timers.register(_upgrade_on_timer, first_interval=0.0)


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
    if bpy.app.timers.is_registered(_upgrade_on_timer):
        bpy.app.timers.unregister(_upgrade_on_timer)
    _scheduled = False

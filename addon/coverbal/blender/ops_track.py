# SPDX-License-Identifier: GPL-3.0-or-later
"""Gesture track editing: Add Gesture Span."""


import bpy
from bpy.props import FloatProperty, IntProperty

from ..core import timing
from . import links
from .ops_common import FRAME_START_SCENE
from .ops_links import link_at, link_poll

class COVERBAL_OT_add_gesture_span(bpy.types.Operator):
    """Add a gesture span to the selected link's gesture track, at the playhead (or over the preview range)"""
    bl_idname = "coverbal.add_gesture_span"
    bl_label = "Add Gesture Span"
    bl_options = {'REGISTER', 'UNDO'}

    link_index: IntProperty(name="Link", default=-1, options={'HIDDEN', 'SKIP_SAVE'},
                            description="Link whose track gets the span (-1: the selected one)")
    frame_start: IntProperty(name="Start", default=FRAME_START_SCENE, options={'SKIP_SAVE'},
                             description="First frame of the span (default: the playhead)")
    seconds: FloatProperty(name="Seconds", default=1.0, min=0.04, soft_max=10.0,
                           description="Length of the span (ignored when a preview range gives the frames)")
    level: IntProperty(name="Level", default=1, min=1, max=9,
                       description="Label of the span: 1 = gesture; models with activity levels have more")

    @classmethod
    def poll(cls, context):
        return link_poll(cls, context, need_active=True)

    def execute(self, context):
        scene = context.scene
        link = link_at(context, self.link_index)
        if link is None:
            self.report({'ERROR'}, "Coverbal: no such link")
            return {'CANCELLED'}
        strip = links.sync(scene, link)
        if strip is None:
            self.report({'ERROR'}, "Coverbal: sound strip '%s' not found" % link.strip)
            return {'CANCELLED'}
        if self.frame_start != FRAME_START_SCENE:
            first = self.frame_start
            end = first + max(1, int(round(self.seconds * timing.scene_fps(scene.render.fps, scene.render.fps_base))))
        elif scene.use_preview_range:
            first, end = scene.frame_preview_start, scene.frame_preview_end + 1
        else:
            first = scene.frame_current
            end = first + max(1, int(round(self.seconds * timing.scene_fps(scene.render.fps, scene.render.fps_base))))
        asked = (first, end - 1)
        first = max(first, int(strip.frame_final_start))
        end = min(end, int(strip.frame_final_end))
        if end <= first:
            self.report({'ERROR'}, "Coverbal: frames %d-%d are outside '%s' (frames %d-%d); move the playhead onto "
                        "the speech" % (asked[0], asked[1], strip.name, strip.frame_final_start,
                                        strip.frame_final_end - 1))
            return {'CANCELLED'}
        try:
            span = links.add_span(scene, link, strip, first, end, self.level)
        except ValueError as e:
            self.report({'ERROR'}, "Coverbal: %s" % e)
            return {'CANCELLED'}
        self.report({'INFO'}, "Coverbal: gesture span %d-%d added to '%s' (channel %d); press Resynthesize"
                    % (first, end - 1, links.track_name(link), span.channel))
        return {'FINISHED'}

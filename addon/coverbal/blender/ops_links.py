# SPDX-License-Identifier: GPL-3.0-or-later
"""Speech link operators: link an armature to a sound strip, pick its model, unlink; Bake Gestures, Resynthesize
and Bake All (the steps are linkbake.py's)."""
import os

import numpy as np

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty

from ..core import models
from . import bake, compat, links
from .jobs import refuse_while_busy
from .ops_common import USER_ERRORS, ReportingJob, active_armature
from .linkbake import (EDITED_TRACK_ITEMS, apply_generated, apply_plan, edited_warning, generate_plans, plan_link,
                       plan_links)

# ---- sound strips -------------------------------------------------------------------------------------

_strip_items_cache = []


def _sound_strip_items(self, context):
    items = [(s.name, s.name, "Sound strip on channel %d" % s.channel) for s in compat.sound_strips(context.scene)]
    items = items or [('NONE', "(no sound strips)", "Add a sound strip in the Video Sequencer first")]
    # Blender keeps only pointers to these strings: hold a reference or the menu shows garbage.
    _strip_items_cache[:] = items
    return items


class COVERBAL_OT_link_strip(bpy.types.Operator):
    """Link the active armature to a sound strip (the active one, or pick one): its speech will drive the
    character's gestures"""
    bl_idname = "coverbal.link_strip"
    bl_label = "Link Sound Strip"
    bl_options = {'REGISTER', 'UNDO'}
    bl_property = "strip"

    strip: EnumProperty(name="Strip", items=_sound_strip_items)

    @classmethod
    def poll(cls, context):
        # Looks at the sequencer itself on every call (no cached state), so + turns on as soon as a strip exists.
        if active_armature(context) is None:
            compat.set_poll_message(cls, "Select the character (its armature or its body) in the 3D viewport")
            return False
        if not compat.sound_strips(context.scene):
            compat.set_poll_message(cls, "The scene has no sound strip: add one (Video Sequencer: Add > Sound)")
            return False
        return True

    def invoke(self, context, event):
        active = compat.active_strip(context.scene)
        if active is not None and active.type == 'SOUND':
            self.strip = active.name
            return self.execute(context)
        context.window_manager.invoke_search_popup(self)
        return {'RUNNING_MODAL'}

    def execute(self, context):
        strip = compat.find_strip(context.scene, self.strip) if self.strip != 'NONE' else None
        if strip is None or strip.type != 'SOUND':
            self.report({'ERROR'}, "Coverbal: no sound strip named '%s'" % self.strip)
            return {'CANCELLED'}
        settings = context.scene.coverbal
        obj = active_armature(context)
        for i, link in enumerate(settings.links):
            if link.armature == obj and links.find_strip(context.scene, link) == strip:
                settings.link_index = i
                return {'FINISHED'}
        link = settings.links.add()
        link.armature = obj
        links.bind(link, strip)
        settings.link_index = len(settings.links) - 1
        bake.ensure_bone_map(obj)
        return {'FINISHED'}


def link_at(context, index):
    """The scene's link number `index` (-1: the selected one), or None."""
    s = context.scene.coverbal
    i = s.link_index if index < 0 else index
    return s.links[i] if 0 <= i < len(s.links) else None


class COVERBAL_OT_pick_model(bpy.types.Operator):
    """Choose the gesture model (.cvb) of the selected link"""
    bl_idname = "coverbal.pick_model"
    bl_label = "Choose Model"
    bl_options = {'REGISTER', 'UNDO'}

    filepath: StringProperty(name="Model File", subtype='FILE_PATH')
    filter_glob: StringProperty(default="*.cvb", options={'HIDDEN'})
    link_index: IntProperty(default=-1, options={'HIDDEN', 'SKIP_SAVE'})

    @classmethod
    def poll(cls, context):
        return link_poll(cls, context, need_active=True)

    @staticmethod
    def start_path(link):
        """Where the file browser opens: the link's model, else the folder of the bundled models."""
        if link is not None and link.model_path:
            return bpy.path.abspath(link.model_path)
        return os.path.join(models.MODELS_DIR, "")

    def invoke(self, context, event):
        self.filepath = self.start_path(link_at(context, self.link_index))
        context.window_manager.fileselect_add(self)
        return {'RUNNING_MODAL'}

    def execute(self, context):
        link = link_at(context, self.link_index)
        if link is None:
            self.report({'ERROR'}, "Coverbal: no link selected")
            return {'CANCELLED'}
        path = bpy.path.abspath(self.filepath)
        if not os.path.isfile(path):
            self.report({'ERROR'}, "Coverbal: model file not found: %s" % path)
            return {'CANCELLED'}
        demo = models.demo_model_path()
        link.model_path = "" if os.path.isfile(demo) and os.path.samefile(path, demo) else self.filepath
        return {'FINISHED'}


class COVERBAL_OT_use_demo_model(bpy.types.Operator):
    """Use the bundled demo model for the selected link (empties its Model field)"""
    bl_idname = "coverbal.use_demo_model"
    bl_label = "Use the Demo Model"
    bl_options = {'REGISTER', 'UNDO'}

    link_index: IntProperty(default=-1, options={'HIDDEN', 'SKIP_SAVE'})

    @classmethod
    def poll(cls, context):
        return link_poll(cls, context, need_active=True)

    def execute(self, context):
        link = link_at(context, self.link_index)
        if link is None:
            return {'CANCELLED'}
        link.model_path = ""
        return {'FINISHED'}


class COVERBAL_OT_unlink_strip(bpy.types.Operator):
    """Remove the selected link (its baked action and its gesture track stay in the file)"""
    bl_idname = "coverbal.unlink_strip"
    bl_label = "Remove Link"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        s = context.scene.coverbal
        if not (0 <= s.link_index < len(s.links)):
            compat.set_poll_message(cls, "No link selected")
            return False
        return True

    def execute(self, context):
        s = context.scene.coverbal
        s.links.remove(s.link_index)
        s.link_index = min(s.link_index, len(s.links) - 1)
        return {'FINISHED'}


def link_poll(cls, context, need_active):
    if refuse_while_busy(cls):
        return False
    s = context.scene.coverbal
    if not len(s.links):
        compat.set_poll_message(cls, "Link an armature to a sound strip first (+ in Speech Links)")
        return False
    if need_active and not (0 <= s.link_index < len(s.links)):
        compat.set_poll_message(cls, "Select a link in the list")
        return False
    return True


class _LinkJob(ReportingJob):
    """A job on one strip link: `link_index` (-1: the selected link). Subclasses implement _plan(context, link).
    From the sidebar (invoke) it runs as a modal job (Esc cancels), from scripts (execute) synchronously."""

    _interactive = False

    @classmethod
    def poll(cls, context):
        return link_poll(cls, context, need_active=True)

    def _link(self, context):
        return link_at(context, self.link_index)

    def invoke(self, context, event):
        self._interactive = True
        return self._start(context)

    def execute(self, context):
        return self._start(context)

    def _start(self, context):
        link = self._link(context)
        if link is None:
            self.report({'ERROR'}, "Coverbal: no such link")
            return {'CANCELLED'}
        try:
            plan = self._plan(context, link)
        except USER_ERRORS as e:
            self.report({'ERROR'}, "Coverbal: %s" % e)
            return {'CANCELLED'}

        def finish(ctx, motion):
            try:
                action = apply_plan(self, ctx, plan, motion)
            except USER_ERRORS as e:
                self.report({'ERROR'}, "Coverbal: %s" % e)
                return {'CANCELLED'}
            self._done(plan, action)
            return {'FINISHED'}

        return self.run_job(context, plan.work, finish, self.bl_idname, modal=self._interactive)


class COVERBAL_OT_bake_gestures(_LinkJob, bpy.types.Operator):
    """Generate gestures from the linked sound strip's speech and bake them onto its armature as a new action
    (an edited gesture track is kept unless you choose to replace it)"""
    bl_idname = "coverbal.bake_gestures"
    bl_label = "Bake Gestures"
    bl_options = {'REGISTER', 'UNDO'}

    link_index: IntProperty(name="Link", default=-1, options={'HIDDEN', 'SKIP_SAVE'},
                            description="Link to bake (-1: the selected one)")
    edited_track: EnumProperty(name="Edited Track", items=EDITED_TRACK_ITEMS, default='ASK', options={'SKIP_SAVE'},
                               description="What to do when the artist edited the gesture track since the last bake")
    track_was_edited: BoolProperty(options={'HIDDEN', 'SKIP_SAVE'},
                                   description="The track was edited when the bake started (what the redo panel says)")

    @classmethod
    def poll(cls, context):
        if not link_poll(cls, context, need_active=True):
            return False
        s = context.scene.coverbal
        link = s.links[s.link_index]
        strip = links.find_strip(context.scene, link)
        problem = ("sound strip '%s' not found" % link.strip) if strip is None else links.sound_problem(strip)
        if link.armature is not None and problem:  # read-only checks; no armature is reported when baking
            compat.set_poll_message(cls, "Cannot bake: %s" % problem)
            return False
        return True

    def invoke(self, context, event):
        self._interactive = True
        link = self._link(context)
        if self.edited_track == 'ASK' and link is not None and links.track_edited(context.scene, link):
            self.edited_track = 'KEEP'
            self.track_was_edited = True
            return context.window_manager.invoke_props_dialog(self, width=320)
        return self._start(context)

    def draw(self, context):  # the dialog invoke shows for an edited track, and the redo panel after the bake
        layout = self.layout
        if not self.track_was_edited:  # nothing to choose: the track is what the last bake wrote
            layout.label(text="Baked from the speech", icon='CHECKMARK')
            return
        layout.label(text="The gesture track was edited.", icon='GREASEPENCIL')
        col = layout.column(align=True)
        col.prop_enum(self, "edited_track", 'KEEP')
        col.prop_enum(self, "edited_track", 'REPLACE')

    def _plan(self, context, link):
        # Seen before the bake (a redo undoes the bake first, so it sees the same track again).
        self.track_was_edited = links.track_edited(context.scene, link)
        return plan_link(context, link, self.edited_track)

    def _done(self, plan, action):
        if plan.kept_edit and self.edited_track == 'ASK':
            self.report({'WARNING'}, edited_warning(plan))
        how = "from the edited gesture track" if plan.kept_edit else "from the speech"
        self.report({'INFO'}, "Coverbal: baked '%s' onto %s %s as action '%s'" % (plan.request.strip_name,
                                                                                  plan.armature, how, action.name))


class COVERBAL_OT_resynthesize(_LinkJob, bpy.types.Operator):
    """Rebuild the selected link's motion from its gesture track (every colour strip in its Gestures channel),
    without running the speech model again"""
    bl_idname = "coverbal.resynthesize"
    bl_label = "Resynthesize"
    bl_options = {'REGISTER', 'UNDO'}

    link_index: IntProperty(name="Link", default=-1, options={'HIDDEN', 'SKIP_SAVE'},
                            description="Link to resynthesize (-1: the selected one)")

    def _plan(self, context, link):
        return plan_link(context, link, resynthesize=True)

    def _done(self, plan, action):
        self.report({'INFO'}, "Coverbal: resynthesized '%s' on %s from its gesture track (%d of %d frames gesture)"
                    % (plan.request.strip_name, plan.armature, int(np.count_nonzero(plan.labels)), len(plan.labels)))


class _BakeAllFlow(ReportingJob):
    """Bake All: every link prepared on the main thread, generated one after the other in one job (modal from
    the sidebar: progress in the status bar, Esc cancels and nothing is baked), then baked on the main thread."""

    _interactive = False

    def _edited_links(self, context):
        return [l for l in context.scene.coverbal.links if l.armature is not None and
                links.track_edited(context.scene, l)]

    def _start(self, context):
        all_links = list(context.scene.coverbal.links)
        plans = plan_links(context, all_links, self.edited_track,
                           lambda link, e: self.report({'ERROR'}, "Coverbal: %s" % e))
        if not plans:
            self.report({'ERROR'}, "Coverbal: none of %d links could be baked" % len(all_links))
            return {'CANCELLED'}

        def finish(ctx, results):
            baked = 0
            for outcome in apply_generated(self, ctx, results, self.edited_track):
                if outcome.error is None:
                    baked += 1
                else:
                    self.report({'ERROR'}, "Coverbal: %s" % outcome.error)
            total = len(all_links)
            if baked == 0:
                self.report({'ERROR'}, "Coverbal: none of %d links could be baked" % total)
                return {'CANCELLED'}
            self.report({'INFO'}, "Coverbal: baked %d of %d links" % (baked, total))
            return {'FINISHED'}

        return self.run_job(context, lambda progress: generate_plans(plans, progress), finish, "bake-all",
                            modal=self._interactive)


class COVERBAL_OT_bake_all(_BakeAllFlow, bpy.types.Operator):
    """Bake gestures for every link of the scene, in the background (Esc cancels); edited gesture tracks are kept
    unless you choose to replace them"""
    bl_idname = "coverbal.bake_all"
    bl_label = "Bake All"
    bl_options = {'REGISTER', 'UNDO'}

    edited_track: EnumProperty(name="Edited Tracks", items=EDITED_TRACK_ITEMS, default='ASK', options={'SKIP_SAVE'},
                               description="What to do with gesture tracks the artist edited since the last bake")

    @classmethod
    def poll(cls, context):
        return link_poll(cls, context, need_active=False)

    def invoke(self, context, event):
        self._interactive = True
        if self.edited_track == 'ASK' and self._edited_links(context):
            self.edited_track = 'KEEP'
            return context.window_manager.invoke_props_dialog(self, width=320)
        return self._start(context)

    def draw(self, context):
        layout = self.layout
        names = ", ".join(l.armature.name for l in self._edited_links(context))
        layout.label(text="Edited tracks: %s" % names, icon='GREASEPENCIL')
        col = layout.column(align=True)
        col.prop_enum(self, "edited_track", 'KEEP')
        col.prop_enum(self, "edited_track", 'REPLACE')

    def execute(self, context):
        return self._start(context)

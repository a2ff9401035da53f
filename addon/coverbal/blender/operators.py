# SPDX-License-Identifier: GPL-3.0-or-later
"""Every operator of the add-on, registered in one place; each concern has its own module:
ops_bonemap (bone map), ops_bvh (Bake BVH Motion), ops_links (speech links and their bakes; the steps are
linkbake's), ops_live (Live Gestures), ops_track (gesture track editing), ops_train (Train Model); ops_common holds
what they share."""
import bpy

from . import ops_bonemap, ops_bvh, ops_links, ops_live, ops_track, ops_train

CLASSES = (ops_bonemap.COVERBAL_OT_auto_bone_map, ops_bonemap.COVERBAL_OT_apply_preset, ops_bvh.COVERBAL_OT_bake_bvh,
           ops_links.COVERBAL_OT_link_strip, ops_links.COVERBAL_OT_unlink_strip, ops_links.COVERBAL_OT_pick_model,
           ops_links.COVERBAL_OT_use_demo_model, ops_links.COVERBAL_OT_bake_gestures, ops_links.COVERBAL_OT_bake_all,
           ops_links.COVERBAL_OT_resynthesize, ops_live.COVERBAL_OT_live_gestures,
           ops_track.COVERBAL_OT_add_gesture_span, ops_train.COVERBAL_OT_train_model)

register, unregister = bpy.utils.register_classes_factory(CLASSES)  # in order, and in reverse order

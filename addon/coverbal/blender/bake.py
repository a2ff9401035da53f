# SPDX-License-Identifier: GPL-3.0-or-later
"""Writing a retargeted motion into a new action, non-destructively.

Our actions carry custom properties (ACTION_SOURCE_KEY = what was baked, e.g. 'bvh:/path' or
'strip:Speech'; ACTION_ARMATURE_KEY = the armature object name). Re-baking the same source onto the same
armature reuses that action (its F-curves are replaced); any other action — the user's — is never
modified. When our action becomes the active one, the user's previous active action is kept: it gets a
fake user and is stashed on a muted NLA track, as Blender's own action editor does.
"""

import bpy
import numpy as np

from ..core import bonemap, quaternions as quat, retarget
from . import compat, keys, rigify

ACTION_SOURCE_KEY = "coverbal_source"
ACTION_ARMATURE_KEY = "coverbal_armature"
NLA_TRACK_NAME = "Coverbal"
STASH_TRACK_NAME = "[Action Stash]"


class BakeError(ValueError):
    pass


# ---- armature -> TargetSkeleton ---------------------------------------------------------------------

def target_skeleton(obj):
    """TargetSkeleton of an armature object from its rest pose (bone.matrix_local) and world matrix."""
    bones = list(obj.data.bones)
    names = [b.name for b in bones]
    index = {n: i for i, n in enumerate(names)}
    parents = [index[b.parent.name] if b.parent else -1 for b in bones]
    rest = np.array([quat.from_matrix(np.array(b.matrix_local)) for b in bones]).reshape(-1, 4)
    heads = np.array([tuple(b.head_local) for b in bones], dtype=np.float64).reshape(-1, 3)
    tails = np.array([tuple(b.tail_local) for b in bones], dtype=np.float64).reshape(-1, 3)
    loc, rot, scale = obj.matrix_world.decompose()
    return retarget.TargetSkeleton(names, parents, rest, heads, tails,
                                   object_rotation=np.array(tuple(rot)), object_location=np.array(tuple(loc)),
                                   object_scale=float(sum(scale) / 3.0))


# ---- bone map stored on the armature object -----------------------------------------------------------

def bone_map_of(obj):
    """{source joint: bone} from obj.coverbal.bone_map (empty targets skipped)."""
    return {item.source: item.target for item in obj.coverbal.bone_map if item.target}


def fill_bone_map(obj, mapping, preset=""):
    """Replaces the stored bone map: one row per training joint (unmapped rows stay, empty)."""
    settings = obj.coverbal
    settings.bone_map.clear()
    for src in bonemap.TRAINING_JOINTS:
        item = settings.bone_map.add()
        item.source = src
        item.target = mapping.get(src, "")
    settings.detected_preset = preset


def auto_fill_bone_map(obj):
    bones = [b.name for b in obj.data.bones]
    index = {n: i for i, n in enumerate(bones)}
    parents = [index[b.parent.name] if b.parent else -1 for b in obj.data.bones]
    mapping, preset = bonemap.auto_map(bones, parents)
    fill_bone_map(obj, mapping, preset)
    return mapping, preset


def ensure_bone_map(obj):
    if not any(item.target for item in obj.coverbal.bone_map):
        auto_fill_bone_map(obj)
    return bone_map_of(obj)


def find_own_action(source_key, armature_name):
    for action in bpy.data.actions:
        if action.get(ACTION_SOURCE_KEY) == source_key and action.get(ACTION_ARMATURE_KEY) == armature_name:
            return action
    return None


def is_own_action(action):
    return action is not None and ACTION_SOURCE_KEY in action.keys()


def write_action(obj, result: retarget.RetargetResult, first_frame, action_name, source_key, mode='ACTIVE'):
    """Keys result onto obj from scene frame first_frame (frame i of the motion -> first_frame + i).

    mode 'ACTIVE': our action becomes the active action (the user's previous one is stashed, not lost);
    'NLA': our action goes into the 'Coverbal' NLA track as a strip at first_frame, active action unchanged.
    All or nothing: if anything fails part-way, obj's animation (active action, NLA tracks and strips, the
    action a re-bake replaces, fake users) is put back as it was and no new action is left; the error is
    re-raised. Returns the action."""
    _check_finite(result)
    undo = _Rollback(obj)
    try:
        action = _write_action(obj, result, first_frame, action_name, source_key, mode, undo)
        _check_finite(result)  # the constrained-bone refinement recomputes the values
    except BaseException as error:
        try:
            undo.rollback()
        except Exception as failure:
            raise BakeError("writing the action onto %s failed (%s) and its animation could not be fully put back "
                            "(%s): use Undo" % (obj.name, error, failure)) from error
        raise
    undo.commit()
    return action


def _check_finite(result):
    bad = [result.bone_names[m] for m in range(len(result.bone_names))
           if not np.all(np.isfinite(result.rotations[:, m]))]
    if result.root_locations is not None and not np.all(np.isfinite(result.root_locations)):
        bad.append("%s (location)" % result.root_bone)
    if bad:
        raise BakeError("the motion holds non-finite values (NaN or infinity) for %s; nothing was written"
                        % ", ".join(bad[:5]))


class _Rollback:
    """What write_action changes on an object, recorded before it changes, to be put back on failure."""

    # NLA strip settings a re-created strip gets back (the others follow from the action and frame_start).
    STRIP_SETTINGS = ("name", "action_frame_start", "action_frame_end", "scale", "repeat", "frame_end",
                      "blend_type", "extrapolation", "blend_in", "blend_out", "use_auto_blend", "mute",
                      "influence", "use_animated_influence", "use_reverse", "use_sync_length", "select")

    def __init__(self, obj):
        self.obj = obj
        ad = obj.animation_data
        self.had_animation_data = ad is not None
        self.action = ad.action if ad is not None else None
        self.slot = compat.action_slot(obj)
        self.tracks = {t.as_pointer() for t in ad.nla_tracks} if ad is not None else set()
        self.strips = {s.as_pointer() for t in ad.nla_tracks for s in t.strips} if ad is not None else set()
        self.actions = {a.as_pointer() for a in bpy.data.actions}
        self.fake_users = {}      # action name -> use_fake_user before we set it
        self.removed_strips = []  # (track name, action, {setting: value}) of NLA strips we removed
        self.replaced = None      # (our earlier action, a full copy of it) when a re-bake rewrites it

    def fake_user(self, action):
        self.fake_users.setdefault(action.name, action.use_fake_user)
        action.use_fake_user = True

    def replacing(self, action):
        """Called before a re-bake clears our earlier action: keeps a full copy of it (keys, handles, modifiers,
        custom properties) to restore. The copy is untagged so that nothing takes it for our action."""
        backup = action.copy()
        for key in (ACTION_SOURCE_KEY, ACTION_ARMATURE_KEY):
            if key in backup.keys():
                del backup[key]
        backup.use_fake_user = False
        self.replaced = (action, backup)

    def removing_strip(self, track, strip):
        settings = {}
        for key in self.STRIP_SETTINGS:
            if hasattr(strip, key):
                settings[key] = getattr(strip, key)
        self.removed_strips.append((track.name, strip.action, int(strip.frame_start), settings))
        self.strips.discard(strip.as_pointer())  # a new strip may get its memory

    def commit(self):
        if self.replaced is not None:
            bpy.data.actions.remove(self.replaced[1])
            self.replaced = None

    def rollback(self):
        obj = self.obj
        ad = obj.animation_data
        created = [a for a in bpy.data.actions if a.as_pointer() not in self.actions]
        if self.replaced is not None:
            created.remove(self.replaced[1])
        if ad is not None:
            for track in [t for t in ad.nla_tracks if t.as_pointer() not in self.tracks]:
                ad.nla_tracks.remove(track)
            for track in ad.nla_tracks:
                for strip in [s for s in track.strips if s.as_pointer() not in self.strips]:
                    track.strips.remove(strip)
            for track_name, action, start, settings in self.removed_strips:
                track = ad.nla_tracks.get(track_name)
                if track is None:
                    continue
                strip = compat.new_nla_strip(track, settings.get("name", action.name), start, action)
                for key, value in settings.items():
                    try:
                        setattr(strip, key, value)
                    except (AttributeError, TypeError, ValueError, RuntimeError):
                        pass
            if self.action is not None:
                compat.assign_action(obj, self.action, self.slot)
            else:
                ad.action = None
        for name, flag in self.fake_users.items():
            action = bpy.data.actions.get(name)
            if action is not None:
                action.use_fake_user = flag
        if self.replaced is not None:
            action, backup = self.replaced
            name, tags = action.name, {k: action[k] for k in (ACTION_SOURCE_KEY, ACTION_ARMATURE_KEY) if k in action}
            fake = action.use_fake_user
            action.user_remap(backup)  # the active action and NLA strips get the copy back
            bpy.data.actions.remove(action)
            backup.name = name
            for key, value in tags.items():
                backup[key] = value
            backup.use_fake_user = fake
            self.replaced = None
        for action in created:
            bpy.data.actions.remove(action)
        if not self.had_animation_data and obj.animation_data is not None:
            obj.animation_data_clear()


def _write_action(obj, result, first_frame, action_name, source_key, mode, undo):
    action = find_own_action(source_key, obj.name)
    if action is None:
        action = bpy.data.actions.new(action_name)
        action[ACTION_SOURCE_KEY] = source_key
        action[ACTION_ARMATURE_KEY] = obj.name
    else:
        undo.fake_user(action)
        undo.replacing(action)
        compat.clear_fcurves(action)
    action.use_fake_user = True  # an NLA-only or replaced action must survive save/reload

    ad = obj.animation_data_create()
    previous = ad.action
    previous_slot = compat.action_slot(obj)
    if mode == 'ACTIVE':
        if previous is not None and previous != action and not is_own_action(previous):
            _stash(obj, previous, undo)
        compat.assign_action(obj, action)
    elif compat.HAS_SLOTTED_ACTIONS:
        # fcurve_ensure_for_datablock needs the action assigned; restore the user's afterwards.
        compat.assign_action(obj, action)

    frames = first_frame + np.arange(result.rotations.shape[0], dtype=np.float64)
    curves = {}  # bone name -> its rotation F-curves, rewritten if the rig must be evaluated (below)
    for m, name in enumerate(result.bone_names):
        pb = obj.pose.bones[name]
        prop, values = keys.rotation_channels(pb, result.rotations[:, m])
        path = 'pose.bones["%s"].%s' % (bpy.utils.escape_identifier(name), prop)
        curves[name] = [compat.new_fcurve(action, obj, path, k, name) for k in range(values.shape[1])]
        for k, fc in enumerate(curves[name]):
            keys.write_channel(fc, frames, values[:, k])
    location_curves = []
    if result.root_bone and result.root_locations is not None:
        path = 'pose.bones["%s"].location' % bpy.utils.escape_identifier(result.root_bone)
        location_curves = [compat.new_fcurve(action, obj, path, k, result.root_bone) for k in range(3)]
        for k, fc in enumerate(location_curves):
            keys.write_channel(fc, frames, result.root_locations[:, k])
    switches = rigify.key_fk_switches(obj, action, result, frames)

    if mode == 'NLA':
        if compat.HAS_SLOTTED_ACTIONS:
            compat.assign_action(obj, previous, previous_slot)
        track = ad.nla_tracks.get(NLA_TRACK_NAME) or ad.nla_tracks.new()
        track.name = NLA_TRACK_NAME
        for strip in list(track.strips):
            if strip.action == action:
                undo.removing_strip(track, strip)
                track.strips.remove(strip)
        compat.new_nla_strip(track, action.name, first_frame, action)
        if previous is not None and switches:
            keyed = {fc.data_path for fc in compat.action_fcurves(previous)}
            for holder in switches:
                if rigify.switch_path(holder) in keyed:
                    result.warnings.append("the active action '%s' keys %s of %s, which overrides the FK "
                                           "switch of the baked NLA strip" % (previous.name,
                                                                             bonemap.RIGIFY_SWITCH_PROPERTY, holder))
    rigify.refine_constrained_bones(obj, result, frames, curves, location_curves)
    return action


def _stash(obj, action, undo):
    """Keeps the user's action: fake user + a muted NLA stash track (unless it is already stashed)."""
    undo.fake_user(action)
    ad = obj.animation_data
    for track in ad.nla_tracks:
        if any(s.action == action for s in track.strips):
            return
    track = ad.nla_tracks.new()
    track.name = STASH_TRACK_NAME
    track.mute = True
    compat.new_nla_strip(track, action.name, int(action.frame_range[0]), action)


def bake_motion(obj, motion: retarget.SourceMotion, first_frame, action_name, source_key, mode='ACTIVE',
                options=retarget.RetargetOptions()):
    """Retargets and writes; returns (action, RetargetResult)."""
    result = retarget.retarget(motion, target_skeleton(obj), ensure_bone_map(obj), options)
    return write_action(obj, result, first_frame, action_name, source_key, mode), result

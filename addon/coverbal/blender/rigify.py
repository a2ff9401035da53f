# SPDX-License-Identifier: GPL-3.0-or-later
"""Rigs whose controls sit under constrained parents (a Rigify generated rig): the IK/FK switches keyed to FK for
the baked limbs, and the constrained bones' keys refined from the rig's own evaluation, pass by pass
(core/retarget.py: basis_under_parent, evaluation_stages). Called by bake.write_action."""
import bpy
import numpy as np

from ..core import bonemap, retarget
from ..core import quaternions as quat
from . import compat, keys

def switch_path(holder):
    return 'pose.bones["%s"]["%s"]' % (bpy.utils.escape_identifier(holder), bonemap.RIGIFY_SWITCH_PROPERTY)


def key_fk_switches(obj, action, result, frames):
    """Keys FK, in our action, on the IK/FK switch of every Rigify limb whose FK controls are baked, so
    the deforming bones follow the baked controls while the action plays. No other action is touched.
    Returns the bones holding the switches."""
    holders = [pb.name for pb in obj.pose.bones if bonemap.RIGIFY_SWITCH_PROPERTY in pb.keys()]
    switches = bonemap.rigify_fk_switches(result.bone_names, holders)
    ends = np.unique([frames[0], frames[-1]])
    constant = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items["CONSTANT"].value
    for holder in switches:
        fc = compat.new_fcurve(action, obj, switch_path(holder), 0, holder)
        keys.write_channel(fc, ends, np.full(len(ends), bonemap.RIGIFY_FK))
        fc.keyframe_points.foreach_set("interpolation", np.full(len(ends), constant, dtype=np.int32))
        fc.update()
    if switches:
        result.notes.append("keyed %s = FK on %s" % (bonemap.RIGIFY_SWITCH_PROPERTY, ", ".join(switches)))
    return switches


def constraint_targets(obj, pose_bone, index):
    """Bones of obj (indices) whose pose the active constraints of pose_bone read; None if it has none."""
    active = [c for c in pose_bone.constraints if not c.mute]
    if not active:
        return None
    out = []
    for c in active:
        if hasattr(c, "targets"):  # Armature constraint
            targets = [(t.target, t.subtarget) for t in c.targets]
        else:
            targets = [(getattr(c, "target", None), getattr(c, "subtarget", ""))]
            targets.append((getattr(c, "pole_target", None), getattr(c, "pole_subtarget", "")))
        out.extend(index[sub] for tgt, sub in targets if tgt == obj and sub in index)
    return out


def rig_dependencies(obj):
    """(parents, plain, dependencies) over obj.data.bones for retarget.evaluation_stages: a bone is plain
    when it has no active constraint, inherits its parent's rotation and has no driven transform."""
    bones = list(obj.data.bones)
    index = {b.name: i for i, b in enumerate(bones)}
    parents = [index[b.parent.name] if b.parent else -1 for b in bones]
    driven = set()
    ad = obj.animation_data
    for d in (ad.drivers if ad else ()):
        path = d.data_path
        if path.startswith('pose.bones["') and path.endswith(("location", "rotation_quaternion", "rotation_euler",
                                                               "rotation_axis_angle", "scale")):
            driven.add(path[len('pose.bones["'):path.index('"]')])
    plain, deps = [], []
    for b in bones:
        targets = constraint_targets(obj, obj.pose.bones[b.name], index)
        plain.append(targets is None and b.use_inherit_rotation and b.name not in driven)
        deps.append(targets or [])
    return parents, plain, deps


def evaluated_rotation(pose_bone):
    return tuple(pose_bone.matrix.to_3x3().normalized().to_quaternion())


def refine_constrained_bones(obj, result, frames, curves, location_curves):
    """Recomputes the basis of keyed bones whose parent chain is constrained (retarget.evaluation_stages)
    from their parents' poses as Blender evaluates them, stage by stage (one scene.frame_set per frame and
    stage), and rewrites their F-curves. Rigs without such bones cost nothing."""
    names = [b.name for b in obj.data.bones]
    index = {n: i for i, n in enumerate(names)}
    parents, plain, deps = rig_dependencies(obj)
    keyed = [index[n] for n in result.bone_names]
    for n in result.bone_names:
        if constraint_targets(obj, obj.pose.bones[n], index) is not None:
            result.warnings.append("bone '%s' has constraints that may override its baked keys" % n)
    stages = retarget.evaluation_stages(parents, plain, deps, keyed)
    last = max(stages.values(), default=0)
    if last == 0 or result.pose_rotations is None:
        return
    scene = bpy.context.scene
    saved_frame = (scene.frame_current, scene.frame_subframe)
    rest = {n: quat.from_matrix(np.array(obj.data.bones[n].matrix_local)) for n in result.bone_names}
    try:
        for stage in range(1, last + 1):
            members = [m for m, n in enumerate(result.bone_names) if stages[index[n]] == stage]
            if not members:
                continue
            parent_poses = np.zeros((len(frames), len(members), 4))
            for f, frame in enumerate(frames):
                scene.frame_set(int(frame))
                for i, m in enumerate(members):
                    parent = obj.pose.bones[result.bone_names[m]].parent
                    parent_poses[f, i] = evaluated_rotation(parent) if parent else quat.IDENTITY
            for i, m in enumerate(members):
                name = result.bone_names[m]
                bone = obj.data.bones[name]
                rest_parent = quat.from_matrix(np.array(bone.parent.matrix_local)) if bone.parent else None
                basis = retarget.basis_under_parent(rest[name], rest_parent, parent_poses[:, i],
                                                    result.pose_rotations[:, m])
                result.rotations[:, m] = quat.make_continuous(basis)
                _, values = keys.rotation_channels(obj.pose.bones[name], result.rotations[:, m])
                for k, fc in enumerate(curves[name]):
                    rewrite_channel(fc, frames, values[:, k])
                if name == result.root_bone and location_curves and result.root_translation is not None:
                    result.root_locations = retarget.location_under_parent(
                        rest[name], rest_parent, parent_poses[:, i], result.root_translation)
                    for k, fc in enumerate(location_curves):
                        rewrite_channel(fc, frames, result.root_locations[:, k])
    finally:
        scene.frame_set(saved_frame[0], subframe=saved_frame[1])


def rewrite_channel(fcurve, frames, values):
    """New values for the keys _write_channel wrote (same frames, interpolation kept)."""
    keys.set_key_values(fcurve, frames, values)
    fcurve.update()

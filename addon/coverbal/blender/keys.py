# SPDX-License-Identifier: GPL-3.0-or-later
"""Keyframes in bulk: F-curve keys written and rewritten with foreach_set, rotations in each bone's own mode."""
import bpy
import numpy as np
from mathutils import Quaternion

def set_key_values(fcurve, frames, values):
    """(frame, value) of every existing key, in one foreach_set."""
    co = np.empty(2 * len(frames), dtype=np.float32)
    co[0::2] = frames
    co[1::2] = values
    fcurve.keyframe_points.foreach_set("co", co)


def write_channel(fcurve, frames, values):
    """Bulk keyframes: keyframe_points.add + foreach_set (about 10x faster than keyframe_insert)."""
    n = len(frames)
    fcurve.keyframe_points.add(n)
    set_key_values(fcurve, frames, values)
    # Dense per-frame keys: linear interpolation follows the samples without Bezier overshoot.
    linear = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items["LINEAR"].value
    fcurve.keyframe_points.foreach_set("interpolation", np.full(n, linear, dtype=np.int32))
    fcurve.update()


def rotation_channels(pose_bone, q):
    """q [F][4] basis quaternions -> (property name, [F][k] values) in the bone's own rotation mode,
    so artists' Euler bones (e.g. Rigify's shoulders, YXZ) are keyed in the channels they edit."""
    mode = pose_bone.rotation_mode
    if mode == 'QUATERNION':
        return "rotation_quaternion", q
    if mode == 'AXIS_ANGLE':
        out = np.empty_like(q)
        for f in range(len(q)):
            axis, angle = Quaternion(q[f]).to_axis_angle()
            out[f] = (angle, *axis)
        return "rotation_axis_angle", out
    out = np.empty((len(q), 3))
    prev = None
    for f in range(len(q)):
        e = Quaternion(q[f]).to_euler(mode) if prev is None else Quaternion(q[f]).to_euler(mode, prev)
        out[f] = tuple(e)
        prev = e
    return "rotation_euler", out

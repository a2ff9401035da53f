# SPDX-License-Identifier: GPL-3.0-or-later
"""Armatures the Blender tests build (imported inside Blender; needs bpy): from an explicit bone list, or from a
skeleton's joint rest positions with each bone pointing at its first child."""
import bpy
import numpy as np


def from_bones(name, bones):
    """bones: (name, parent or None, head, tail) or (name, parent, head, tail, roll), parents first. The object,
    linked into the scene and active."""
    data = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, data)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode='EDIT')
    for bone in bones:
        bname, parent, head, tail = bone[:4]
        eb = data.edit_bones.new(bname)
        eb.head, eb.tail = head, tail
        if len(bone) > 4:
            eb.roll = bone[4]
        if parent:
            eb.parent = data.edit_bones[parent]
    bpy.ops.object.mode_set(mode='OBJECT')
    return obj


def skeleton_bones(names, parents, rest_positions, skip=None, leaf_tail=(0, 0, 0.09), roll=None):
    """The bone list of a skeleton [J]: joint j's bone runs from its rest position to its first child's (a child at
    the same place does not count), a leaf's by leaf_tail; skip[j] leaves a joint out (BVH end sites); roll(j) gives
    each bone's roll (default 0)."""
    rest = np.asarray(rest_positions, dtype=float)
    bones = []
    for j, n in enumerate(names):
        if skip is not None and skip[j]:
            continue
        kids = [c for c, p in enumerate(parents) if p == j and np.linalg.norm(rest[c] - rest[j]) > 1e-6]
        tail = rest[kids[0]] if kids else rest[j] + np.asarray(leaf_tail, dtype=float)
        parent = names[parents[j]] if parents[j] >= 0 else None
        bones.append((n, parent, rest[j], tail, roll(j) if roll else 0.0))
    return bones

# SPDX-License-Identifier: GPL-3.0-or-later
"""Retargeting by world-space rotation deltas, on numpy arrays (no bpy).

Frames and conventions
  * "world" is Blender's world frame: Z up, metres, characters face -Y.
  * Source skeleton (e.g. the ZEGGS training skeleton, converted from BVH Y-up by ``bvh_to_blender``):
    rest_positions [J][3] and rest_rotations [J][4] are world-space joint frames of its rest pose;
    a SourceMotion adds world_rotations [F][J][4] and root_positions [F][3] per frame.
  * Target armature: rest_rotations [B][4] and rest_heads/rest_tails [B][3] are in armature space
    (Blender's ``bone.matrix_local``, ``head_local``, ``tail_local``); object_rotation [4] and object_scale
    (uniform) place the armature in the world.

The transfer, per mapped pair (source joint j -> target bone b) and frame t:
    D(t, j)            = S_world(t, j) * S_rest(j)^-1                 world delta of the source from its rest
    D'(t, j)           = F * H * D(t, j) * F^-1                      the delta in the character's facing frame
    T_world(t, b)      = D'(t, j) * A(j)^-1 * T_rest_world(b)
H (optional) cancels the speaker's mean heading about world Z. F is the rotation about world Z from the
source's facing to the character's facing (each found from its rest pose: forward = (left arm - right arm)
x up), so a character turned in the scene gestures relative to its own front. A(j) is the rest
alignment: the shortest rotation taking the source bone's rest direction (turned by F) onto the target
bone's rest direction (ZEGGS rests with arms straight up, most characters in a T or A pose; without A the
arms would swing the wrong way). A = identity for the root, where a direction is ambiguous, and for the
clavicles, whose source rest is the neutral pose and whose source "bone" is no clavicle direction
(RetargetOptions.neutral_rest_joints).
T_world is then turned into each pose bone's local rotation (``rotation_quaternion`` of the basis):
    P(b) = P(parent) * (R_rest(parent)^-1 * R_rest(b)) * basis(b)     (armature space, rotations only)
    basis(b) = R_rest(b)^-1 * R_rest(parent) * P(parent)^-1 * P(b)
Unmapped bones on the way (twist bones, an extra spine bone) keep basis = identity, so they are carried
by their parents exactly as Blender will evaluate them; unmapped bones get no keys at all.
"""
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

from . import quaternions as quat

# BVH Y-up -> Blender Z-up: (x, y, z) -> (x, -z, y) is a +90 degree rotation about X.
BVH_TO_BLENDER = quat.from_axis_angle([1.0, 0.0, 0.0], np.pi / 2.0)


class RetargetError(ValueError):
    """The bone map or skeletons cannot be retargeted (message is meant for the artist)."""


@dataclass
class SourceSkeleton:
    names: List[str]
    parents: List[int]           # [J], -1 for the root
    rest_positions: np.ndarray   # [J][3] world, metres
    rest_rotations: np.ndarray   # [J][4] world

    def index(self, name):
        return self.names.index(name)


@dataclass
class SourceMotion:
    skeleton: SourceSkeleton
    fps: float
    world_rotations: np.ndarray  # [F][J][4] world
    root_positions: np.ndarray   # [F][3] world, metres (the root joint's position)
    gesture_labels: Optional[np.ndarray] = None  # [F] per-frame labels of generated motion, shown in the sequencer
    label_names: Optional[List[str]] = None      # [K] the model's label names

    @property
    def frames(self):
        return int(self.world_rotations.shape[0])


@dataclass
class TargetSkeleton:
    names: List[str]
    parents: List[int]           # [B], -1 for a root bone
    rest_rotations: np.ndarray   # [B][4] armature space (bone.matrix_local rotation)
    rest_heads: np.ndarray       # [B][3] armature space
    rest_tails: np.ndarray       # [B][3] armature space
    object_rotation: np.ndarray = field(default_factory=lambda: quat.IDENTITY.copy())  # [4]
    object_location: np.ndarray = field(default_factory=lambda: np.zeros(3))        # [3]
    object_scale: float = 1.0

    def world_heads(self):
        """[B][3] rest head positions in world space."""
        return self.object_location + self.object_scale * quat.rotate(self.object_rotation, self.rest_heads)

    def world_tails(self):
        return self.object_location + self.object_scale * quat.rotate(self.object_rotation, self.rest_tails)


@dataclass
class RetargetOptions:
    face_forward: bool = True    # remove the source's mean heading so the character faces its own front
    root_motion: bool = False    # also transfer the root translation (scaled by hip height); else in place
    # Keep the feet planted: when the bone of the root joint (the hips) carries unmapped limbs hanging below it
    # (legs: chains with no mapped bone that reach down by LEG_REACH of the rig's height), its rotation is not
    # keyed. The mapped bones above it reach their world orientations anyway (the lean is carried by the
    # spine), and the legs keep their rest pose instead of swinging with the speaker's pelvis.
    plant_legs: bool = True
    min_alignment_fraction: float = 0.02  # bone directions shorter than this * skeleton size are ignored
    # Source joints whose rest positions give left and right (facing = (left - right) x up); the first pair
    # present in the bone map is used, else the facing rotation F is the identity.
    facing_pairs: tuple = (("LeftArm", "RightArm"), ("LeftShoulder", "RightShoulder"), ("LeftHand", "RightHand"))
    # Source joints aligned rest to rest (A = identity): the target bone moves from its own rest by the
    # source's world delta. The ZEGGS clavicles: their rest (all channels zero) is the speaker's relaxed
    # shoulder, but the joint sits at the chest centre, so its "bone" (chest centre -> upper arm) rises about
    # 40 degrees while a character's clavicle (neck base -> upper arm) is level or drops; matching those
    # directions would lift the character's shoulders by that difference on every frame (a shrug).
    neutral_rest_joints: tuple = ("LeftShoulder", "RightShoulder")


@dataclass
class RetargetResult:
    bone_names: List[str]              # [M] target bones that receive rotation keys (parents first)
    rotations: np.ndarray              # [F][M][4] basis rotation_quaternion per bone, sign-continuous
    root_bone: Optional[str] = None    # bone receiving location keys when root_motion is on
    root_locations: Optional[np.ndarray] = None  # [F][3] basis location of root_bone
    warnings: List[str] = field(default_factory=list)
    # [F][M][4] armature-space pose rotation P(b) each bone must reach (what `rotations` gives when every
    # parent is carried by the plain parent chain); basis_under_parent turns it into a basis for a parent
    # whose pose Blender evaluated (constrained parents).
    pose_rotations: Optional[np.ndarray] = None
    root_translation: Optional[np.ndarray] = None  # [F][3] armature-space head offset of root_bone from rest
    notes: List[str] = field(default_factory=list)  # what the bake did besides keying bones (for reports)


def bvh_to_blender_positions(p, unit_scale=0.01):
    """BVH positions [..., 3] (Y up, file units; ZEGGS uses centimetres) -> Blender world (Z up, metres)."""
    p = np.asarray(p, dtype=np.float64)
    return unit_scale * np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


def bvh_to_blender_rotations(q):
    """BVH world rotations [..., 4] -> Blender world: C q C^-1 with C = BVH_TO_BLENDER."""
    return quat.multiply(quat.multiply(BVH_TO_BLENDER, q), quat.conjugate(BVH_TO_BLENDER))


def source_skeleton_from_bvh(names, parents, offsets, unit_scale=0.01):
    """Rest skeleton of a BVH file: all channels zero, so every world rotation is the identity and each
    joint sits at its parent's position plus its offset (offsets [J][3] in file units, Y up)."""
    offsets = np.asarray(offsets, dtype=np.float64)
    rest = np.zeros_like(offsets)
    for j, p in enumerate(parents):
        rest[j] = offsets[j] + (rest[p] if p >= 0 else 0.0)
    count = len(names)
    return SourceSkeleton(list(names), list(parents), bvh_to_blender_positions(rest, unit_scale),
                          np.tile(quat.IDENTITY, (count, 1)))


def _topological_order(parents):
    order, seen = [], set()

    def visit(i):
        if i in seen:
            return
        if parents[i] >= 0:
            visit(parents[i])
        seen.add(i)
        order.append(i)

    for i in range(len(parents)):
        visit(i)
    return order


def _nearest_mapped_descendants(parents, mapped, j):
    """Source joints in `mapped` below j with no mapped joint in between."""
    children = [[] for _ in parents]
    for i, p in enumerate(parents):
        if p >= 0:
            children[p].append(i)
    found, stack = [], list(children[j])
    while stack:
        i = stack.pop()
        if i in mapped:
            found.append(i)
        else:
            stack.extend(children[i])
    return found


def _extent(points):
    points = np.asarray(points)
    return float(np.linalg.norm(points.max(axis=0) - points.min(axis=0))) if len(points) else 0.0


def _leaf_direction(target: TargetSkeleton, b, parent_b, heads, tails, min_length):
    """Rest direction [3] (world) of a mapped target bone b with no mapped bone below it (a hand).

    Its tail when the rig's tails follow its chains: the tail of its mapped parent parent_b (a forearm)
    points at b's head (within 25 degrees). Rigs imported from FBX without bone orientation have every tail
    along one axis instead (the GENEA avatar's all point up, the hand's too, while its fingers point
    out): then the direction to the centroid of b's children (the finger roots), or without children the
    parent's chain direction (a straight wrist)."""
    tail = tails[b] - heads[b]
    if parent_b is None:
        return tail
    chain = heads[b] - heads[parent_b]
    parent_tail = tails[parent_b] - heads[parent_b]
    norms = np.linalg.norm(chain) * np.linalg.norm(parent_tail)
    if norms > 0.0 and np.dot(chain, parent_tail) >= np.cos(np.radians(25.0)) * norms:
        return tail
    kids = [i for i, p in enumerate(target.parents) if p == b]
    if kids:
        to_kids = np.mean(heads[kids], axis=0) - heads[b]
        if np.linalg.norm(to_kids) >= min_length:
            return to_kids
    return chain


def rest_alignments(source: SourceSkeleton, target: TargetSkeleton, pairs, min_fraction=0.02, facing=None,
                    neutral_rest=()):
    """A(j) [4] per mapped source joint (dict j -> quaternion), see the module docstring.

    The bone direction of j is towards its single nearest mapped descendant (both skeletons); a leaf uses
    the direction to its only child (an End Site) in the source and, in the target, head -> tail or what
    _leaf_direction finds when the rig's tails are arbitrary. Joints in `neutral_rest` (indices) keep
    A = identity: their source rest is already the neutral pose the target's rest shows (see
    RetargetOptions.neutral_rest_joints).
    """
    mapped = {j: b for j, b in pairs}
    facing = quat.IDENTITY if facing is None else facing
    src_size = _extent(source.rest_positions)
    tgt_heads = target.world_heads()
    tgt_tails = target.world_tails()
    tgt_size = _extent(tgt_heads)
    mapped_ancestor = {}
    for j in mapped:
        p = source.parents[j]
        while p >= 0 and p not in mapped:
            p = source.parents[p]
        mapped_ancestor[j] = p
    out = {}
    for j, b in mapped.items():
        out[j] = quat.IDENTITY.copy()
        if mapped_ancestor[j] < 0:
            continue  # the root: both skeletons stand up and face -Y; keep its rest as is
        if j in neutral_rest:
            continue
        below = _nearest_mapped_descendants(source.parents, mapped, j)
        if len(below) == 1:
            c = below[0]
            src_dir = source.rest_positions[c] - source.rest_positions[j]
            tgt_dir = tgt_heads[mapped[c]] - tgt_heads[b]
        elif not below:
            kids = [i for i, p in enumerate(source.parents) if p == j]
            if len(kids) != 1:
                continue
            src_dir = source.rest_positions[kids[0]] - source.rest_positions[j]
            parent = mapped_ancestor[j]
            parent_b = mapped[parent] if _nearest_mapped_descendants(source.parents, mapped, parent) == [j] \
                else None
            tgt_dir = _leaf_direction(target, b, parent_b, tgt_heads, tgt_tails, min_fraction * tgt_size)
        else:
            continue  # a branching joint (chest): no single direction to align
        if (np.linalg.norm(src_dir) < min_fraction * src_size or
                np.linalg.norm(tgt_dir) < min_fraction * tgt_size):
            continue
        out[j] = quat.from_two_vectors(quat.rotate(facing, src_dir), tgt_dir)
    return out


def _yaw_of_facing(left, right):
    """Yaw (radians about world Z, 0 = facing -Y) of a body whose left/right points are given."""
    forward = np.cross(np.asarray(left) - np.asarray(right), [0.0, 0.0, 1.0])
    if np.hypot(forward[0], forward[1]) < 1e-9:
        return None
    return float(np.arctan2(forward[0], -forward[1]))


def facing_rotation(source: SourceSkeleton, target: TargetSkeleton, pairs, facing_pairs):
    """F [4]: rotation about world Z from the source's rest facing to the target's (identity if unknown)."""
    mapped = dict(pairs)
    heads = target.world_heads()
    for left, right in facing_pairs:
        if left not in source.names or right not in source.names:
            continue
        jl, jr = source.index(left), source.index(right)
        if jl not in mapped or jr not in mapped:
            continue
        ys = _yaw_of_facing(source.rest_positions[jl], source.rest_positions[jr])
        yt = _yaw_of_facing(heads[mapped[jl]], heads[mapped[jr]])
        if ys is not None and yt is not None:
            return quat.from_axis_angle([0.0, 0.0, 1.0], yt - ys)
    return quat.IDENTITY.copy()


def heading_correction(deltas_root):
    """Rotation about world Z [4] that cancels the circular-mean heading of the root deltas [F][4]."""
    forward = quat.rotate(deltas_root, np.array([0.0, -1.0, 0.0]))
    yaw = np.arctan2(forward[:, 0], -forward[:, 1])  # rotation about Z taking -Y to the forward direction
    mean_yaw = np.arctan2(np.mean(np.sin(yaw)), np.mean(np.cos(yaw)))
    return quat.from_axis_angle([0.0, 0.0, 1.0], -mean_yaw)


def resolve_pairs(source: SourceSkeleton, target: TargetSkeleton, bone_map: Dict[str, str]):
    """Checks a bone map {source joint: target bone}; returns ([(j, b)], warnings). Raises RetargetError
    when nothing usable is left."""
    pairs, warnings, used = [], [], {}
    for src_name, tgt_name in bone_map.items():
        if not tgt_name:
            continue
        if src_name not in source.names:
            warnings.append("source joint '%s' is not in the motion" % src_name)
            continue
        if tgt_name not in target.names:
            warnings.append("bone '%s' (mapped from '%s') is not in the armature" % (tgt_name, src_name))
            continue
        if tgt_name in used:
            warnings.append("bone '%s' is mapped twice ('%s' and '%s'); keeping the first"
                            % (tgt_name, used[tgt_name], src_name))
            continue
        used[tgt_name] = src_name
        pairs.append((source.index(src_name), target.names.index(tgt_name)))
    if not pairs:
        raise RetargetError("no bone of the bone map matches this armature%s" %
                            ((": " + "; ".join(warnings[:3])) if warnings else ""))
    return pairs, warnings


LEG_REACH = 0.25  # a hanging limb reaches at least this fraction of the rig's height below the root bone's head


def hanging_limbs(target: TargetSkeleton, mapped, root_b):
    """Child bones of root_b heading chains that hold no mapped bone and reach at least LEG_REACH of the rig's
    height below root_b's head (world z): the legs a pelvis rotation would swing. mapped: target bone indices."""
    heads, tails = target.world_heads(), target.world_tails()
    points = np.vstack([heads, tails])
    height = float(points[:, 2].max() - points[:, 2].min())
    if height <= 0:
        return []
    children = {}
    for b, p in enumerate(target.parents):
        children.setdefault(p, []).append(b)

    def subtree(b):
        out, stack = [], [b]
        while stack:
            i = stack.pop()
            out.append(i)
            stack.extend(children.get(i, []))
        return out

    limbs = []
    for c in children.get(root_b, []):
        bones = subtree(c)
        if any(i in mapped for i in bones):
            continue
        lowest = min(min(heads[i][2], tails[i][2]) for i in bones)
        if heads[root_b][2] - lowest >= LEG_REACH * height:
            limbs.append(c)
    return limbs


def retarget(motion: SourceMotion, target: TargetSkeleton, bone_map: Dict[str, str],
             options: RetargetOptions = RetargetOptions()) -> RetargetResult:
    source = motion.skeleton
    pairs, warnings = resolve_pairs(source, target, bone_map)
    frames = motion.frames
    if frames == 0:
        raise RetargetError("the motion has no frames")
    facing = facing_rotation(source, target, pairs, options.facing_pairs)
    neutral = {source.index(n) for n in options.neutral_rest_joints if n in source.names}
    align = rest_alignments(source, target, pairs, options.min_alignment_fraction, facing, neutral)

    # World deltas D(t, j) [F][4] of the mapped source joints.
    deltas = {j: quat.multiply(motion.world_rotations[:, j], quat.conjugate(source.rest_rotations[j]))
              for j, _ in pairs}
    root_j = next((j for j, _ in pairs if not any(
        p in deltas for p in _ancestors(source.parents, j))), pairs[0][0])
    heading = heading_correction(deltas[root_j]) if options.face_forward else quat.IDENTITY
    notes = []
    rotated = list(pairs)  # the pairs whose target bone gets rotation keys
    if options.plant_legs and len(pairs) > 1:
        root_bone = dict(pairs)[root_j]
        legs = hanging_limbs(target, {b for _, b in pairs}, root_bone)
        if legs:
            rotated = [(j, b) for j, b in pairs if j != root_j]
            notes.append("%s is not rotated, so what hangs below it (%s) stays planted; the spine carries the lean "
                         "(Keep Feet Planted)" % (target.names[root_bone], ", ".join(target.names[b] for b in legs)))
    to_character = quat.multiply(facing, heading)  # F * H
    facing_inv = quat.conjugate(facing)
    obj_inv = quat.conjugate(target.object_rotation)

    # Desired armature-space pose rotation P(t, b) [F][4] for every mapped target bone.
    desired = {}
    for j, b in rotated:
        rest_world = quat.multiply(target.object_rotation, target.rest_rotations[b])
        delta = quat.multiply(quat.multiply(to_character, deltas[j]), facing_inv)  # D' = F H D F^-1
        world = quat.multiply(delta, quat.multiply(quat.conjugate(align[j]), rest_world))
        desired[b] = quat.multiply(obj_inv, world)

    # Walk the target hierarchy (parents first) over every bone on a path to a mapped bone.
    needed = set()
    for b in desired:
        i = b
        while i >= 0 and i not in needed:
            needed.add(i)
            i = target.parents[i]
    pose = {}
    basis = {}
    rest = target.rest_rotations
    for b in _topological_order(target.parents):
        if b not in needed:
            continue
        p = target.parents[b]
        if p >= 0:
            # Parent frame carried to b's rest: P(parent) * R_rest(parent)^-1 * R_rest(b)   [F][4]
            carried = quat.multiply(pose[p], quat.multiply(quat.conjugate(rest[p]), rest[b]))
        else:
            carried = np.tile(rest[b], (frames, 1))
        if b in desired:
            pose[b] = desired[b]
            basis[b] = quat.multiply(quat.conjugate(carried), desired[b])
        else:
            pose[b] = carried  # unmapped: basis stays identity

    order = [b for b in _topological_order(target.parents) if b in basis]
    rotations = np.stack([basis[b] for b in order], axis=1)
    rotations = quat.make_continuous(quat.normalize(rotations))
    result = RetargetResult([target.names[b] for b in order], rotations, warnings=warnings,
                            pose_rotations=np.stack([desired[b] for b in order], axis=1), notes=notes)

    if options.root_motion:
        root_b = dict(pairs)[root_j]
        # Steps scale with hip height above the floor (world z = 0; a child takes shorter steps). A root at or
        # below the floor (some rigs put it there) or a source without height gives no usable ratio: keep the
        # speaker's distances.
        src_height = float(np.mean(motion.root_positions[:, 2]))
        tgt_height = float(target.world_heads()[root_b][2])
        scale = tgt_height / src_height if src_height > 1e-3 and tgt_height > 1e-3 else 1.0
        delta_world = quat.rotate(to_character, (motion.root_positions - motion.root_positions[0]) * scale)
        delta_arm = quat.rotate(obj_inv, delta_world) / target.object_scale
        p = target.parents[root_b]
        frame = (quat.multiply(pose[p], quat.multiply(quat.conjugate(rest[p]), rest[root_b])) if p >= 0
                 else np.tile(rest[root_b], (frames, 1)))
        result.root_bone = target.names[root_b]
        result.root_locations = quat.rotate(quat.conjugate(frame), delta_arm)
        result.root_translation = delta_arm
    return result


def basis_under_parent(rest_bone, rest_parent, parent_pose, pose):
    """Basis rotation [F][4] that gives a bone the armature-space pose rotation `pose` [F][4] under a parent
    whose pose rotation is `parent_pose` [F][4] (as Blender evaluated it, constraints included):
        basis = (R_rest(parent)^-1 R_rest(b))^-1 P(parent)^-1 P(b)
    rest_parent None: a root bone, basis = R_rest(b)^-1 P(b)."""
    carried = _carried_rest(rest_bone, rest_parent, parent_pose, len(pose))
    return quat.normalize(quat.multiply(quat.conjugate(carried), pose))


def location_under_parent(rest_bone, rest_parent, parent_pose, translation):
    """Basis location [F][3] moving a bone's head by `translation` [F][3] (armature space) under a parent
    with the evaluated pose rotation parent_pose [F][4] (parent scale assumed 1)."""
    carried = _carried_rest(rest_bone, rest_parent, parent_pose, len(translation))
    return quat.rotate(quat.conjugate(carried), translation)


def _carried_rest(rest_bone, rest_parent, parent_pose, frames):
    """[F][4] the bone's rest frame carried by its parent's pose, P(parent) R_rest(parent)^-1 R_rest(b): the
    frame its basis acts in (R_rest(b) for a root bone, rest_parent None)."""
    if rest_parent is None:
        return np.broadcast_to(rest_bone, (frames, 4))
    return quat.multiply(parent_pose, quat.multiply(quat.conjugate(rest_parent), rest_bone))


def evaluation_stages(parents, plain, dependencies, keyed):
    """In which pass of the rig's own evaluation each keyed bone's basis can be computed.

    The retarget assumes each bone's pose is its parent's pose carried to its rest, times its basis. That
    holds for a keyed bone when every bone between it and its nearest keyed ancestor (or the root) is
    `plain` (no constraints, inherits rotation, not driven). A rig like Rigify's puts constrained MCH bones
    there: their pose follows other bones (a copy of the chest, of the root's rotation, ...), so the basis
    must be computed from the parent's pose as Blender evaluates it, once every keyed bone that pose
    depends on has its final keys.

    parents [B] (-1 = root); plain [B] bools; dependencies [B] lists of bones whose pose a bone's
    constraints read (targets in the same armature); keyed: indices of the keyed bones.
    Returns {bone: stage}: 0 = the plain parent-chain basis is exact; k >= 1 = needs the parent's evaluated
    pose from an evaluation in which every bone of stage < k is final (stage 1: the rig as it evaluates
    with stage-0 keys). A bone whose chain is plain up to a keyed ancestor needs no evaluation (0): its
    basis is exact once that ancestor reaches its pose, which only delays the stages of bones reading it.
    """
    keyed = set(keyed)
    stage, needs = {}, {}

    def upstream_keyed(start):
        """Keyed bones reached from `start` through parents and constraint targets (stopping at keyed)."""
        found, seen, stack = set(), set(), [start]
        while stack:
            i = stack.pop()
            if i < 0 or i in seen:
                continue
            seen.add(i)
            if i in keyed:
                found.add(i)
                continue
            stack.append(parents[i])
            stack.extend(dependencies[i])
        return found

    def visit(b, active):
        if b in stage:
            return stage[b]
        if b in active:  # a dependency cycle through constraints: evaluate after everything it reads
            return 0
        active.add(b)
        p, anchor, is_plain = parents[b], -1, True
        while p >= 0:
            if p in keyed:
                anchor = p
                break
            if not plain[p]:
                is_plain = False
                break
            p = parents[p]
        if is_plain:
            stage[b] = visit(anchor, active) if anchor >= 0 else 0
            needs[b] = False
        else:
            stage[b] = 1 + max([visit(m, active) for m in upstream_keyed(parents[b])] or [0])
            needs[b] = True
        active.discard(b)
        return stage[b]

    for b in sorted(keyed):
        visit(b, set())
    return {b: (stage[b] if needs[b] else 0) for b in keyed}


def _ancestors(parents, j):
    p = parents[j]
    while p >= 0:
        yield p
        p = parents[p]

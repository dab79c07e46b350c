"""Joint positions of a blended animation onto an armature of another naming, keeping its rest pose.

A name map (the server's /api/name_maps: Mixamo, CMU's BVH conversions, our own BVH)
says which bone's head each standard joint is; an end site it names ("Head_End"), which
Blender's BVH importer makes no bone of, is the tail of the bone it ends. A bone that is a joint ("driven") is
turned so that the armature's next joints below it point where the animation's do:
one such joint (a limb) by the least rotation from where its parent carries it, keeping
the twist it inherits; several (the hips: spine and both legs; the chest: neck and both
shoulders) by the rotation that aligns the frame of the middle one and the left-right
line. Bones between joints (Spine1, LeftShoulder, fingers) keep their rest pose relative
to their parent. The rest pose (edit bones) is never changed; the root bone moves with
the pelvis, scaled by the ratio of the armature's legs to the animation's. The motion is
in the armature's own space, stood up along the world's up as the object's rotation
carries it there (a Mixamo FBX import is turned 90 degrees about x and scaled 0.01: its
armature space is y up, in centimetres) and keeping its heading relative to the armature
(an object turned about the world's up turns the walk with it); the object's origin is the
floor, and a copy placed elsewhere plays the same.
Positions come y up (the server's world) and are turned into Blender's z up: (x, y, z) -> (x, -z, y).
"""

import bpy
from mathutils import Matrix, Quaternion, Vector


class MapError(Exception):
    pass


def _key(name):
    return name.rsplit(":", 1)[-1].lower()


def choose_map(armature, maps):
    """(map name, {joint: bone name}, {joint: bone name}) of the first head-anchored map whose
    points all name bones of the armature (case and a "mixamorig:"-style prefix ignored): the
    joints at a bone's head, and the end sites ("Head_End") at a bone's tail, as Blender's BVH
    importer makes them (no bone of their own). Raises MapError naming the closest map's
    missing bones."""
    bones = {_key(b.name): b.name for b in armature.data.bones}

    def end_site(name):
        k = _key(name)
        return bones.get(k[:-4]) if k.endswith("_end") and k not in bones else None
    closest = None
    for m in maps:
        if m.get("anchor") != "head":
            continue  # CMU's ASF naming names bone ends; Blender has no ASF armatures
        heads, tails, missing = {}, {}, []
        for joint, point in m["joints"].items():
            names = point["between"] if isinstance(point, dict) else [point]
            for n in names:
                if _key(n) not in bones and end_site(n) is None:
                    missing.append(n)
            if isinstance(point, str):
                if _key(point) in bones:
                    heads[joint] = bones[_key(point)]
                elif end_site(point) is not None:
                    tails[joint] = end_site(point)
        if not missing:
            return m["name"], heads, tails
        if closest is None or len(missing) < len(closest[1]):
            closest = (m["name"], missing)
    detail = "" if closest is None else " (closest: %s, which lacks %s)" % (closest[0], ", ".join(closest[1][:8]))
    raise MapError("The bones of '%s' match none of the name maps (Mixamo, CMU BVH, sketch2mocap)%s: rename them, "
                   "or deselect it to get a new armature" % (armature.name, detail))


def _to_blender(p):
    return Vector((p[0], -p[2], p[1]))


def _from_blender(v):
    return [v[0], v[2], -v[1]]


def bones_json(armature):
    """The armature's bones as /api/rig_map takes them: names, parents, and heads and tails in
    world space, y up (metres when the scene's unit is)."""
    m = armature.matrix_world
    return [{"name": b.name, "parent": b.parent.name if b.parent else None,
             "head": _from_blender(m @ b.head_local), "tail": _from_blender(m @ b.tail_local)}
            for b in armature.data.bones]


def map_from_server(answer):
    """(map name, heads, tails) from /api/rig_map's answer: a joint at a bone's head (a name),
    at a bone's tail ({"tail": name}); points between two bones are not driven."""
    heads, tails = {}, {}
    for joint, point in answer["joints"].items():
        if isinstance(point, str):
            heads[joint] = point
        elif isinstance(point, dict) and "tail" in point:
            tails[joint] = point["tail"]
    return answer["map"], heads, tails


def _frame(primary, lateral):
    e1 = primary.normalized()
    e2 = (lateral - lateral.dot(e1) * e1).normalized()
    return Matrix((e1, e2, e1.cross(e2))).transposed()


class _Bone:
    pass


def _plan(armature, joint_of_bone, tail_joint_of_bone):
    """Bones parents first, each with its rest orientation and, when driven, its targets."""
    order = []

    def visit(b):
        order.append(b)
        for c in b.children:
            visit(c)
    for b in armature.data.bones:
        if b.parent is None:
            visit(b)
    plan = []
    for b in order:
        x = _Bone()
        x.name = b.name
        x.parent = b.parent.name if b.parent else None
        x.rest = b.matrix_local.to_quaternion()
        x.head = b.head_local.copy()
        x.joint = joint_of_bone.get(b.name)
        x.targets = []  # (joint, rest vector from this bone's head)
        if x.joint is not None:
            # The next joints below: heads of driven bones, and end sites at the tails of
            # this bone or of the undriven bones on the way.
            stack = [b]
            while stack:
                c = stack.pop(0)
                if c is not b and c.name in joint_of_bone:
                    x.targets.append((joint_of_bone[c.name], c.head_local - b.head_local))
                    continue
                if c.name in tail_joint_of_bone:
                    x.targets.append((tail_joint_of_bone[c.name], c.tail_local - b.head_local))
                stack.extend(c.children)
        plan.append(x)
    return plan


def _lateral_pair(targets):
    lefts = [t for t in targets if t[0].startswith("left_")]
    rights = [t for t in targets if t[0].startswith("right_")]
    middle = [t for t in targets if not t[0].startswith(("left_", "right_"))]
    if lefts and rights and middle:
        return middle[0], lefts[0], rights[0]
    return None


def leg_length(points):
    return ((points["left_knee"] - points["left_hip"]).length + (points["left_foot"] - points["left_knee"]).length)


def retarget(armature, joints, frames, joint_of_bone, tail_joint_of_bone=None, frame_start=1,
             action_name="sketch2mocap"):
    """Keys an action on `armature`: `frames` are lists of 63 numbers (21 joints, y up, metres) in
    the order of `joints`; `joint_of_bone` names the joint at each driven bone's head,
    `tail_joint_of_bone` the end sites at bone tails. Returns the action."""
    plan = _plan(armature, joint_of_bone, tail_joint_of_bone or {})
    index = {j: i for i, j in enumerate(joints)}
    bone_of_joint = {j: b for b, j in joint_of_bone.items()}
    rest_points = {j: armature.data.bones[b].head_local for j, b in bone_of_joint.items()}
    # The world's up in the armature's space (+y for a Mixamo FBX import), and the least
    # rotation that carries z there: the motion stands up in the armature's space, and keeps
    # its heading relative to the armature (turned with the object about the world's up).
    up = armature.matrix_world.to_quaternion().inverted() @ Vector((0.0, 0.0, 1.0))
    to_armature = Vector((0.0, 0.0, 1.0)).rotation_difference(up)

    def pos(frame, j):
        i = 3 * index[j]
        return to_armature @ _to_blender(frame[i:i + 3])
    # The motion is in the armature's space (its object may be moved, turned, scaled),
    # its floor at the armature's origin, scaled by the legs (our size when not mapped).
    legs = [j for j in ("left_hip", "left_knee", "left_foot") if j in rest_points]
    scale = 1.0
    if len(legs) == 3 and frames:
        src = leg_length({j: pos(frames[0], j) for j in legs})
        if src > 1e-6:
            scale = leg_length(rest_points) / src
    root = next((x for x in plan if x.joint == "pelvis"), None)

    if armature.animation_data is None:
        armature.animation_data_create()
    action = bpy.data.actions.new(action_name)
    armature.animation_data.action = action
    driven = [x for x in plan if x.joint is not None]
    rot = {x.name: [] for x in driven}
    loc = []
    for frame in frames:
        delta = {}
        for x in plan:
            dp = delta.get(x.parent, Quaternion())
            d = dp
            if x.joint is not None and x.targets:
                o = pos(frame, x.joint)
                want = [(j, r, pos(frame, j) - o) for j, r in x.targets]
                trio = _lateral_pair([(j, r) for j, r, _ in want])
                if trio is not None:
                    v = {j: w for j, _, w in want}
                    (m, rm), (l, rl), (r_, rr) = trio
                    d = (_frame(v[m], v[l] - v[r_]) @ _frame(rm, rl - rr).transposed()).to_quaternion()
                else:
                    _, r, w = want[0]
                    d = (dp @ r).rotation_difference(w) @ dp
            delta[x.name] = d
            if x.joint is not None:
                q = x.rest.inverted() @ dp.inverted() @ d @ x.rest
                prev = rot[x.name][-1] if rot[x.name] else None
                if prev is not None and prev.dot(q) < 0:
                    q = -q
                rot[x.name].append(q)
        if root is not None:
            # Across the floor: the rest head moved as the pelvis moves; up: the pelvis's
            # height over the floor (the plane through the origin across `up`).
            p, p0 = pos(frame, "pelvis"), pos(frames[0], "pelvis")
            moved = p - p0
            across = moved - moved.dot(up) * up
            want = root.head - root.head.dot(up) * up + scale * across + scale * p.dot(up) * up
            loc.append(root.rest.inverted() @ (want - root.head))

    def curves(path, group, values, width):
        for i in range(width):
            fc = action.fcurves.new(path, index=i, action_group=group)
            fc.keyframe_points.add(len(values))
            co = []
            for f, v in enumerate(values):
                co += [frame_start + f, v[i]]
            fc.keyframe_points.foreach_set("co", co)
            fc.update()
    for x in driven:
        pb = armature.pose.bones[x.name]
        pb.rotation_mode = 'QUATERNION'
        curves('pose.bones["%s"].rotation_quaternion' % x.name, x.name, rot[x.name], 4)
    if root is not None:
        curves('pose.bones["%s"].location' % root.name, root.name, loc, 3)
    for pb in armature.pose.bones:
        if pb.name not in rot:
            pb.rotation_mode = 'QUATERNION'
            pb.rotation_quaternion = Quaternion()
            pb.location = Vector()
            pb.scale = Vector((1, 1, 1))
    return action

#!/usr/bin/env python3
"""Writes the glTF fixtures of tests/rigs_test.cc (committed next to this script, so that a
machine without Blender still tests the assimp reader). Run from this folder:

    python3 make_gltf.py

minimal_rig.gltf   a Mixamo-named skeleton (mixamorig: prefix) in centimetres and z up
                   under an "Armature" node that scales it by 0.01 and turns it y up, with
                   two animations ("Walk", "Wave"), 5 keys each at 30 fps
minimal_rig_expected.json   every joint's world position (metres, y up) at every key,
                   computed here by plain forward kinematics of the same numbers
mesh_only.gltf     one triangle and no animation
not_humanoid.gltf  an animated chain of four nodes (a tail, not a figure)
"""
import base64, json, math, struct

def quat_axis(axis, deg):
    h = math.radians(deg) / 2
    s = math.sin(h)
    return [axis[0] * s, axis[1] * s, axis[2] * s, math.cos(h)]  # glTF order x y z w

def qmul(a, b):
    ax, ay, az, aw = a; bx, by, bz, bw = b
    return [aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz]

def qrot(q, v):
    x, y, z, w = q
    m = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    return [sum(m[r][c] * v[c] for c in range(3)) for r in range(3)]

class Buffer:
    def __init__(self):
        self.data = b""; self.views = []; self.accessors = []
    def add(self, floats, kind, count, minmax=False):
        offset = len(self.data)
        self.data += struct.pack("<%df" % len(floats), *floats)
        self.views.append({"buffer": 0, "byteOffset": offset, "byteLength": 4 * len(floats)})
        acc = {"bufferView": len(self.views) - 1, "componentType": 5126, "count": count, "type": kind}
        if minmax:
            acc["min"] = [min(floats)]; acc["max"] = [max(floats)]
        self.accessors.append(acc)
        return len(self.accessors) - 1
    def gltf(self):
        return [{"byteLength": len(self.data),
                 "uri": "data:application/octet-stream;base64," + base64.b64encode(self.data).decode()}]

def zup(v):  # a y-up offset written in the armature's z-up frame (Rx(-90) turns it back)
    return [v[0], -v[2], v[1]]

def humanoid():
    """(name, parent, y-up offset in cm) in a T-pose, 1.8 m tall, left at +x."""
    j = [("Hips", None, [0, 95, 0]), ("Spine", "Hips", [0, 15, 0]), ("Spine1", "Spine", [0, 15, 0]),
         ("Spine2", "Spine1", [0, 15, 0]), ("Neck", "Spine2", [0, 10, 0]), ("Head", "Neck", [0, 10, 0]),
         ("HeadTop_End", "Head", [0, 20, 0])]
    for side, x in (("Left", 1), ("Right", -1)):
        j += [(side + "Shoulder", "Spine2", [3 * x, 8, 0]), (side + "Arm", side + "Shoulder", [14 * x, 0, 0]),
              (side + "ForeArm", side + "Arm", [28 * x, 0, 0]), (side + "Hand", side + "ForeArm", [25 * x, 0, 0]),
              (side + "HandMiddle1", side + "Hand", [9 * x, 0, 0]), (side + "UpLeg", "Hips", [9 * x, -5, 0]),
              (side + "Leg", side + "UpLeg", [0, -42, 0]), (side + "Foot", side + "Leg", [0, -42, 0]),
              (side + "ToeBase", side + "Foot", [0, -6, 12])]
    return j

def animations():
    """name -> {joint: [(translation or None, rotation quaternion or None) per key]} in the joints' frames."""
    walk, wave = {}, {}
    for k in range(5):
        walk.setdefault("Hips", []).append(([4.0 * k, -20.0 * k, 95.0 + 2 * k],  # z-up frame: forward is -y
                                            quat_axis([0, 0, 1], 10.0 * k)))
        for side, s in (("Left", 1), ("Right", -1)):
            walk.setdefault(side + "UpLeg", []).append((None, quat_axis([1, 0, 0], s * 15.0 * k)))
            walk.setdefault(side + "Leg", []).append((None, quat_axis([1, 0, 0], 12.0 * k)))
        wave.setdefault("LeftArm", []).append((None, quat_axis([0, 1, 0], -18.0 * k)))
        wave.setdefault("LeftForeArm", []).append((None, qmul(quat_axis([0, 1, 0], -10.0 * k),
                                                               quat_axis([1, 0, 0], 7.0 * k))))
    return {"Walk": walk, "Wave": wave}

def write_rig():
    buf = Buffer()
    joints = humanoid()
    names = [n for n, _, _ in joints]
    nodes = [{"name": "Armature", "rotation": quat_axis([1, 0, 0], -90), "scale": [0.01, 0.01, 0.01],
              "children": [1]}]
    for n, parent, off in joints:
        node = {"name": "mixamorig:" + n, "translation": zup(off)}
        kids = [1 + names.index(c) for c, p, _ in joints if p == n]
        if kids: node["children"] = kids
        nodes.append(node)
    times = buf.add([k / 30.0 for k in range(5)], "SCALAR", 5, minmax=True)
    anims, expected = [], {}
    arm_rot = quat_axis([1, 0, 0], -90)
    for name, tracks in animations().items():
        samplers, channels = [], []
        for joint, keys in tracks.items():
            node = 1 + names.index(joint)
            if keys[0][0] is not None:
                out = buf.add([c for t, _ in keys for c in t], "VEC3", len(keys))
                samplers.append({"input": times, "output": out, "interpolation": "LINEAR"})
                channels.append({"sampler": len(samplers) - 1, "target": {"node": node, "path": "translation"}})
            out = buf.add([c for _, r in keys for c in r], "VEC4", len(keys))
            samplers.append({"input": times, "output": out, "interpolation": "LINEAR"})
            channels.append({"sampler": len(samplers) - 1, "target": {"node": node, "path": "rotation"}})
        anims.append({"name": name, "samplers": samplers, "channels": channels})
        frames = []
        for k in range(5):
            world = {}
            for n, parent, off in joints:
                t, r = zup(off), [0, 0, 0, 1]
                if n in tracks:
                    if tracks[n][k][0] is not None: t = tracks[n][k][0]
                    r = tracks[n][k][1]
                if parent is None:  # under the Armature: scale 0.01, turned y up
                    pr, pp = arm_rot, [0, 0, 0]
                    world[n] = (qmul(pr, r), [0.01 * c for c in qrot(pr, t)], 0.01)
                else:
                    pr, pp, s = world[parent]
                    world[n] = (qmul(pr, r), [pp[i] + s * qrot(pr, t)[i] for i in range(3)], s)
            frames.append({n: [round(c, 7) for c in world[n][1]] for n in names})
        expected[name] = frames
    gltf = {"asset": {"version": "2.0", "generator": "sketch2mocap tests/data/make_gltf.py"},
            "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes, "animations": anims,
            "buffers": buf.gltf(), "bufferViews": buf.views, "accessors": buf.accessors}
    json.dump(gltf, open("minimal_rig.gltf", "w"), indent=1)
    json.dump(expected, open("minimal_rig_expected.json", "w"), indent=1)

def write_mesh_only():
    buf = Buffer()
    pos = buf.add([0, 0, 0, 1, 0, 0, 0, 1, 0], "VEC3", 3)
    buf.accessors[pos]["min"] = [0, 0, 0]; buf.accessors[pos]["max"] = [1, 1, 0]
    gltf = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
            "nodes": [{"name": "Triangle", "mesh": 0}], "meshes": [{"primitives": [{"attributes": {"POSITION": pos}}]}],
            "buffers": buf.gltf(), "bufferViews": buf.views, "accessors": buf.accessors}
    json.dump(gltf, open("mesh_only.gltf", "w"), indent=1)

def write_not_humanoid():
    buf = Buffer()
    nodes = [{"name": "tail%d" % i, "translation": [0, 0.2, 0] if i else [0, 1, 0]} for i in range(4)]
    for i in range(3): nodes[i]["children"] = [i + 1]
    times = buf.add([k / 30.0 for k in range(3)], "SCALAR", 3, minmax=True)
    samplers, channels = [], []
    for i in range(4):
        out = buf.add([c for k in range(3) for c in quat_axis([0, 0, 1], 10.0 * k)], "VEC4", 3)
        samplers.append({"input": times, "output": out, "interpolation": "LINEAR"})
        channels.append({"sampler": i, "target": {"node": i, "path": "rotation"}})
    gltf = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes,
            "animations": [{"name": "Swish", "samplers": samplers, "channels": channels}],
            "buffers": buf.gltf(), "bufferViews": buf.views, "accessors": buf.accessors}
    json.dump(gltf, open("not_humanoid.gltf", "w"), indent=1)

write_rig()
write_mesh_only()
write_not_humanoid()

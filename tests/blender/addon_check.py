# Run by tests/blender_addon_test.cc in `blender --background`:
#   blender -b --factory-startup --python-exit-code 1 --python addon_check.py -- ZIP SERVER_URL SKETCH.json OUT.json
# Installs the add-on from its zip, draws the sketch's strokes as the Annotate tool stores
# them (in 3D, in front of a camera, shuffled and some reversed, without parts), and drives
# the add-on's operators: the errors a user meets, Search, preview, Apply onto a
# Mixamo-named armature (built here) and onto a new one. What it saw goes to OUT.json;
# the C++ test checks it against the server.
import http.server
import json
import math
import random
import socket
import sys
import threading

import bpy
from mathutils import Euler, Vector

zip_path, url, sketch_path, out_path = sys.argv[sys.argv.index("--") + 1:]
out = {}

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.preferences.addon_install(filepath=zip_path)
bpy.ops.preferences.addon_enable(module="sketch2mocap")
import sketch2mocap  # noqa: E402  (installed just now)
out["installed"] = sketch2mocap.__file__
prefs = bpy.context.preferences.addons["sketch2mocap"].preferences
scene = bpy.context.scene
state = scene.sketch2mocap


def run(op):
    try:
        result = op()
    except RuntimeError as e:  # an operator's ERROR report is raised in background mode
        return {"result": "CANCELLED", "status": state.status, "raised": str(e)}
    return {"result": sorted(result)[0], "status": state.status}


# A camera looking along +y at the plane y = 0, orthographic, the render frame the canvas.
sketch = json.load(open(sketch_path))
W, H = sketch["width"], sketch["height"]
scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = W, H, 100
scene.render.fps = 30
cam_data = bpy.data.cameras.new("Camera")
cam_data.type = 'ORTHO'
cam_data.ortho_scale = 4.0
cam = bpy.data.objects.new("Camera", cam_data)
scene.collection.objects.link(cam)
cam.location = (0.0, -10.0, 1.0)
cam.rotation_euler = Euler((math.pi / 2, 0, 0))
scene.camera = cam
bpy.context.view_layer.update()

# 1. Nothing drawn.
out["nothing_drawn"] = run(lambda: bpy.ops.sketch2mocap.search())

# The strokes, as the Annotate tool stores them: scene.grease_pencil, a layer, a frame,
# strokes of 3D points (here on the plane y = 0, seen by the camera).
S = cam_data.ortho_scale
gp = bpy.data.grease_pencils.new("Annotations")
scene.grease_pencil = gp
layer = gp.layers.new("Note", set_active=True)
frame = layer.frames.new(scene.frame_current)
rng = random.Random(3)
originals = [s["points"] for s in sketch["poses"][0]["strokes"]]
order = list(range(len(originals)))
rng.shuffle(order)
drawn = []
for k, i in enumerate(order):
    pts = originals[i] if k % 2 == 0 else list(reversed(originals[i]))
    drawn.append(pts)
    stroke = frame.strokes.new()
    stroke.points.add(count=len(pts))
    for p, (x, y) in zip(stroke.points, pts):
        p.co = ((x / W - 0.5) * S, 0.0, cam.location.z + (0.5 - y / H) * S * H / W)
out["drawn"] = drawn

# 2. No server: a port nothing listens on.
s = socket.socket()
s.bind(("127.0.0.1", 0))
free_port = s.getsockname()[1]
s.close()
prefs.server = "http://127.0.0.1:%d" % free_port
out["no_server"] = run(lambda: bpy.ops.sketch2mocap.search())


# 3. A server of another API version, and one without a version.
class Other(http.server.BaseHTTPRequestHandler):
    answer = {}

    def do_GET(self):
        body = json.dumps(Other.answer).encode()
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *a):
        pass


other = http.server.HTTPServer(("127.0.0.1", 0), Other)
threading.Thread(target=other.serve_forever, daemon=True).start()
prefs.server = "http://127.0.0.1:%d" % other.server_address[1]
Other.answer = {"database": "x", "clips": [], "api_version": 999}
out["other_version"] = run(lambda: bpy.ops.sketch2mocap.search())
Other.answer = {"database": "x", "clips": []}
out["no_version"] = run(lambda: bpy.ops.sketch2mocap.search())
other.shutdown()

# 4. Search on the real server, through the camera.
prefs.server = url
body, seen = sketch2mocap.strokes.sketch(bpy.context, 'CAMERA')
body["top"] = state.top
if state.vary:  # on by default, as the sketch pad's "vary actions"
    body["vary_actions"] = sketch2mocap.VARY_ACTIONS
out["sent"] = body
out["search"] = run(lambda: bpy.ops.sketch2mocap.search())
out["results"] = [{"clip": r.clip, "description": r.description, "score": r.score, "time": r.time, "error": r.error}
                  for r in state.results]

# A Grease Pencil object's strokes count too (in world space: its transform applies) when
# it is the active object.
gpo_data = bpy.data.grease_pencils.new("GP")
gpo = bpy.data.objects.new("GP", gpo_data)
scene.collection.objects.link(gpo)
gpo.location = (0.5, 0.0, 0.25)
gp_frame = gpo_data.layers.new("Lines").frames.new(scene.frame_current)
gp_stroke = gp_frame.strokes.new()
gp_stroke.points.add(count=2)
gp_stroke.points[0].co, gp_stroke.points[1].co = (0.0, 0.0, 0.0), (0.4, 0.0, 0.0)
bpy.context.view_layer.objects.active = gpo
bpy.context.view_layer.update()
gp_body, _ = sketch2mocap.strokes.sketch(bpy.context, 'CAMERA')
out["gp_object"] = {"strokes": len(gp_body["poses"][0]["strokes"]), "last": gp_body["poses"][0]["strokes"][-1]["points"]}
bpy.data.objects.remove(gpo)

# 5. Picking the first result previews it.
state.active = 0
pv = sketch2mocap.preview.state
out["preview"] = {"clip": pv["clip"], "first": pv["first"], "last": pv["last"], "frames": len(pv["frames"]),
                  "status": state.status}

# 6. Apply onto a Mixamo-named armature: T-pose, its own proportions (not ours), turned
# and moved, bones with rolls as an FBX import has them; then onto CMU and our namings.
M = "mixamorig:"
bones = {  # name: (parent, head, tail)
    "Hips": (None, (0, 0, 0.95), (0, 0, 1.05)),
    "Spine": ("Hips", (0, 0, 1.05), (0, 0, 1.17)),
    "Spine1": ("Spine", (0, 0, 1.17), (0, 0, 1.29)),
    "Spine2": ("Spine1", (0, 0, 1.29), (0, 0, 1.43)),
    "Neck": ("Spine2", (0, 0, 1.43), (0, 0, 1.53)),
    "Head": ("Neck", (0, 0, 1.53), (0, 0, 1.73)),
    "HeadTop_End": ("Head", (0, 0, 1.73), (0, 0, 1.78)),
    "LeftUpLeg": ("Hips", (0.09, 0, 0.93), (0.09, 0, 0.50)),
    "LeftLeg": ("LeftUpLeg", (0.09, 0, 0.50), (0.09, 0.01, 0.08)),
    "LeftFoot": ("LeftLeg", (0.09, 0.01, 0.08), (0.09, -0.12, 0.02)),
    "LeftToeBase": ("LeftFoot", (0.09, -0.12, 0.02), (0.09, -0.18, 0.02)),
    "LeftShoulder": ("Spine2", (0.04, 0, 1.40), (0.17, 0, 1.41)),
    "LeftArm": ("LeftShoulder", (0.17, 0, 1.41), (0.45, 0, 1.41)),
    "LeftForeArm": ("LeftArm", (0.45, 0, 1.41), (0.71, 0, 1.41)),
    "LeftHand": ("LeftForeArm", (0.71, 0, 1.41), (0.79, 0, 1.41)),
    "LeftHandMiddle1": ("LeftHand", (0.79, 0, 1.41), (0.83, 0, 1.41)),
}
for name in list(bones):
    if name.startswith("Left"):
        parent, h, t = bones[name]
        parent = parent.replace("Left", "Right")
        bones[name.replace("Left", "Right")] = (parent, (-h[0], h[1], h[2]), (-t[0], t[1], t[2]))


def build_armature(name, bones, prefix="", location=(0, 0, 0), turn=0.0):
    data = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, data)
    scene.collection.objects.link(obj)
    obj.location = location
    obj.rotation_euler = Euler((0, 0, math.radians(turn)))
    bpy.context.view_layer.objects.active = obj
    for o in scene.objects:
        o.select_set(o == obj)
    bpy.ops.object.mode_set(mode='EDIT')
    for i, (bone, (parent, h, t)) in enumerate(bones.items()):
        eb = data.edit_bones.new(prefix + bone)
        eb.head, eb.tail, eb.roll = h, t, 0.3 * i
    for bone, (parent, h, t) in bones.items():
        if parent:
            data.edit_bones[prefix + bone].parent = data.edit_bones[prefix + parent]
    bpy.ops.object.mode_set(mode='OBJECT')
    return obj


def apply_and_record(obj, prefix=""):
    """Apply onto `obj` (selected, active); its rest pose before and after, the action, and
    every frame's bone heads and tails in world space."""
    bpy.context.view_layer.objects.active = obj
    for o in scene.objects:
        o.select_set(o == obj)
    rest = {b.name: list(b.head_local) + list(b.tail_local) for b in obj.data.bones}
    res = run(lambda: bpy.ops.sketch2mocap.apply())
    act = obj.animation_data.action if obj.animation_data else None
    rec = {"apply": res, "action": act.name if act else None,
           "frame_range": list(act.frame_range) if act else None,
           "rest_kept": rest == {b.name: list(b.head_local) + list(b.tail_local) for b in obj.data.bones},
           "matrix_world": [list(r) for r in obj.matrix_world], "frames": []}
    if act:
        for f in range(int(act.frame_range[0]), int(act.frame_range[1]) + 1):
            scene.frame_set(f)
            heads = {b.name[len(prefix):]: list(obj.matrix_world @ b.head) for b in obj.pose.bones}
            heads.update({b.name[len(prefix):] + "@tail": list(obj.matrix_world @ b.tail) for b in obj.pose.bones})
            rec["frames"].append(heads)
    return rec


mixamo = build_armature("Mixamo", bones, M, location=(2.0, 1.0, 0.0), turn=30)
out["timeline"] = {"fps": scene.render.fps, "ranges": sketch2mocap._chosen_ranges(state)}
out["mixamo"] = apply_and_record(mixamo, M)
out["apply_mixamo"] = out["mixamo"]["apply"]

# The CMU BVH naming (cgspeed's conversions) as Blender's BVH importer makes it: the end
# site Head_End is the Head bone's tail, not a bone.
cmu = {  # name: (parent, head, tail)
    "Hips": (None, (0, 0, 1.0), (0, 0, 1.1)),
    "LowerBack": ("Hips", (0, 0, 1.0), (0, 0, 1.12)),
    "Spine": ("LowerBack", (0, 0, 1.12), (0, 0, 1.25)),
    "Spine1": ("Spine", (0, 0, 1.25), (0, 0, 1.45)),
    "Neck": ("Spine1", (0, 0, 1.45), (0, 0, 1.52)),
    "Neck1": ("Neck", (0, 0, 1.52), (0, 0, 1.58)),
    "Head": ("Neck1", (0, 0, 1.58), (0, 0, 1.80)),
    "LHipJoint": ("Hips", (0, 0, 1.0), (0.1, 0, 0.95)),
    "LeftUpLeg": ("LHipJoint", (0.1, 0, 0.95), (0.1, 0, 0.52)),
    "LeftLeg": ("LeftUpLeg", (0.1, 0, 0.52), (0.1, 0, 0.09)),
    "LeftFoot": ("LeftLeg", (0.1, 0, 0.09), (0.1, -0.13, 0.02)),
    "LeftShoulder": ("Spine1", (0, 0, 1.45), (0.18, 0, 1.43)),
    "LeftArm": ("LeftShoulder", (0.18, 0, 1.43), (0.46, 0, 1.43)),
    "LeftForeArm": ("LeftArm", (0.46, 0, 1.43), (0.72, 0, 1.43)),
    "LeftHand": ("LeftForeArm", (0.72, 0, 1.43), (0.80, 0, 1.43)),
    "LeftFingerBase": ("LeftHand", (0.80, 0, 1.43), (0.84, 0, 1.43)),
}
for name in list(cmu):
    if name.startswith(("Left", "LHip")):
        parent, h, t = cmu[name]
        parent = parent.replace("Left", "Right").replace("LHip", "RHip")
        cmu[name.replace("Left", "Right").replace("LHip", "RHip")] = (parent, (-h[0], h[1], h[2]), (-t[0], t[1], t[2]))
out["cmu"] = apply_and_record(build_armature("CMU", cmu, location=(-2.0, 0.5, 0.0), turn=-45))

# 7. An armature whose bones follow no map: an error that says so.
other_data = bpy.data.armatures.new("Odd")
odd = bpy.data.objects.new("Odd", other_data)
scene.collection.objects.link(odd)
bpy.context.view_layer.objects.active = odd
for o in scene.objects:
    o.select_set(o == odd)
bpy.ops.object.mode_set(mode='EDIT')
other_data.edit_bones.new("Bone").tail = (0, 0, 1)
bpy.ops.object.mode_set(mode='OBJECT')
out["apply_odd"] = run(lambda: bpy.ops.sketch2mocap.apply())

# 8. Nothing selected: a new armature (Blender's BVH importer on the server's BVH).
for o in scene.objects:
    o.select_set(False)
bpy.context.view_layer.objects.active = None
before = set(scene.objects)
out["apply_new"] = run(lambda: bpy.ops.sketch2mocap.apply())
new = [o for o in scene.objects if o not in before and o.type == 'ARMATURE']
out["new"] = {"armatures": len(new), "bones": len(new[0].data.bones) if new else 0,
              "frame_range": list(new[0].animation_data.action.frame_range) if new else None}
# 9. That armature selected: retargeted with our own names.
if new:
    out["ours"] = apply_and_record(new[0])

json.dump(out, open(out_path, "w"))
print("S2M_ADDON_CHECK done")

# Run by tests/blender_addon_test.cc in `blender --background`:
#   blender -b --factory-startup --python-exit-code 1 --python addon_real_rigs.py -- ZIP SERVER_URL SKETCH.json OUT.json RIG...
# Installs the add-on, searches the sketch's strokes (drawn as annotations in front of a
# camera), then imports each RIG file as a user does (Blender's FBX and glTF importers:
# a Mixamo FBX comes in turned 90 degrees about x at scale 0.01) and applies the first
# result onto its armature. Writes, per rig, the armature's rest, the status, and every
# frame's bone heads in world space; the C++ test checks them against the server's blend.
import json
import math
import sys

import bpy
from mathutils import Euler

zip_path, url, sketch_path, out_path = sys.argv[sys.argv.index("--") + 1:][:4]
rigs = sys.argv[sys.argv.index("--") + 5:]

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.preferences.addon_install(filepath=zip_path)
bpy.ops.preferences.addon_enable(module="sketch2mocap")
import sketch2mocap  # noqa: E402  (installed just now)

bpy.context.preferences.addons["sketch2mocap"].preferences.server = url
scene = bpy.context.scene
state = scene.sketch2mocap
scene.render.fps = 30

# The sketch's strokes as annotations on the plane y = 0, seen by an orthographic camera
# whose render frame is the canvas.
sketch = json.load(open(sketch_path))
W, H = sketch["width"], sketch["height"]
scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = W, H, 100
cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
cam.data.type, cam.data.ortho_scale = 'ORTHO', 4.0
scene.collection.objects.link(cam)
cam.location, cam.rotation_euler = (0.0, -10.0, 1.0), Euler((math.pi / 2, 0, 0))
scene.camera = cam
scene.grease_pencil = bpy.data.grease_pencils.new("Annotations")
frame = scene.grease_pencil.layers.new("Note", set_active=True).frames.new(scene.frame_current)
for s in sketch["poses"][0]["strokes"]:
    stroke = frame.strokes.new()
    stroke.points.add(count=len(s["points"]))
    for p, (x, y) in zip(stroke.points, s["points"]):
        p.co = ((x / W - 0.5) * 4.0, 0.0, 1.0 + (0.5 - y / H) * 4.0 * H / W)
bpy.context.view_layer.update()
out = {"search": str(bpy.ops.sketch2mocap.search()), "rigs": {}}
state.active = 0
out["timeline"] = {"fps": scene.render.fps, "ranges": sketch2mocap._chosen_ranges(state)}


def import_rig(path):
    before = set(bpy.data.objects)
    if path.lower().endswith((".glb", ".gltf")):
        import numpy
        numpy.bool = bool  # Blender 3.4's glTF importer still uses numpy.bool, gone from numpy 1.24
        bpy.ops.import_scene.gltf(filepath=path)
    else:
        bpy.ops.import_scene.fbx(filepath=path)
    new = [o for o in bpy.data.objects if o not in before]
    return [o for o in new if o.type == 'ARMATURE'][0], new


for path in rigs:
    arm, new = import_rig(path)
    if arm.animation_data:  # the file's own take: Apply replaces it
        arm.animation_data.action = None
    for o in scene.objects:
        o.select_set(o == arm)
    bpy.context.view_layer.objects.active = arm
    scene.frame_set(1)
    rec = {"armature": arm.name, "matrix_world": [list(r) for r in arm.matrix_world],
           "rest": {b.name: list(arm.matrix_world @ b.head_local) for b in arm.data.bones}}
    # An importer may set the scene's frame rate (Unreal's FBX: 25), which the blend takes.
    rec["timeline"] = {"fps": scene.render.fps, "ranges": sketch2mocap._chosen_ranges(state)}
    try:
        rec["apply"] = str(bpy.ops.sketch2mocap.apply())
    except RuntimeError as e:
        rec["apply"] = "raised: " + str(e)
    rec["status"] = state.status
    rec["frames"] = []
    act = arm.animation_data.action if arm.animation_data else None
    if act:
        for f in range(int(act.frame_range[0]), int(act.frame_range[1]) + 1):
            scene.frame_set(f)
            rec["frames"].append({b.name: list(arm.matrix_world @ b.head) for b in arm.pose.bones})
    out["rigs"][path] = rec
    for o in new:
        bpy.data.objects.remove(o, do_unlink=True)

json.dump(out, open(out_path, "w"))
print("S2M_ADDON_RIGS done")

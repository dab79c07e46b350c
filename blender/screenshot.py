# The README's picture of the add-on's panel, taken by Blender itself under Xvfb
# (scripts/blender-screenshot.sh runs it): the walk sketch drawn as annotation strokes in
# front of the camera, searched, the top result picked (its preview playing in orange)
# and applied onto a new armature.
#   blender --factory-startup --enable-event-simulate --window-geometry 0 0 1500 900 --python blender/screenshot.py -- ZIP URL SKETCH.json OUT.png
import json
import math
import sys

import bpy
from mathutils import Euler

zip_path, url, sketch_path, out_png = sys.argv[sys.argv.index("--") + 1:]
bpy.ops.preferences.addon_install(filepath=zip_path)
bpy.ops.preferences.addon_enable(module="sketch2mocap")
bpy.context.preferences.addons["sketch2mocap"].preferences.server = url
scene = bpy.context.scene
for o in list(scene.objects):
    bpy.data.objects.remove(o)
sketch = json.load(open(sketch_path))
W, H = sketch["width"], sketch["height"]
scene.render.resolution_x, scene.render.resolution_y = W, H
cam_data = bpy.data.cameras.new("Camera")
cam_data.type = 'ORTHO'
cam_data.ortho_scale = 4.0
cam = bpy.data.objects.new("Camera", cam_data)
scene.collection.objects.link(cam)
cam.location = (0.0, -10.0, 1.0)
cam.rotation_euler = Euler((math.pi / 2, 0, 0))
scene.camera = cam
scene.cursor.location = (1.2, 0.0, 0.0)


def draw_strokes(area):
    # Annotation data as the Annotate tool makes it (the operator flags it as annotations).
    with bpy.context.temp_override(area=area):
        bpy.ops.gpencil.annotation_add()
    layer = scene.grease_pencil.layers.active or scene.grease_pencil.layers.new("Note", set_active=True)
    layer.thickness = 4
    layer.color = (0.1, 0.1, 0.1)
    frame = layer.frames.new(scene.frame_current)
    for s in sketch["poses"][0]["strokes"]:
        stroke = frame.strokes.new()
        stroke.points.add(count=len(s["points"]))
        for p, (x, y) in zip(stroke.points, s["points"]):
            p.co = ((x / W - 0.5) * 4.0, 0.0, 1.0 + (0.5 - y / H) * 4.0 * H / W)


def view3d():
    for area in bpy.context.window.screen.areas:
        if area.type == 'VIEW_3D':
            return area
    return None


def setup():
    area = view3d()
    region = next(r for r in area.regions if r.type == 'WINDOW')
    space = area.spaces.active
    space.show_region_ui = True
    space.region_3d.view_perspective = 'CAMERA'
    space.overlay.show_floor = True
    draw_strokes(area)
    with bpy.context.temp_override(area=area, region=region):
        bpy.ops.sketch2mocap.search()
        scene.sketch2mocap.active = 0
        bpy.ops.sketch2mocap.apply()
    arm = [o for o in scene.objects if o.type == 'ARMATURE'][0]
    arm.location.x = -1.3
    # Blender 3.4 cannot pick a sidebar tab from Python: close the splash and click our
    # tab, the fourth (Item, Tool, View, sketch2mocap), as a user would (--enable-event-simulate).
    win = bpy.context.window_manager.windows[0]
    win.event_simulate('ESC', 'PRESS')
    win.event_simulate('ESC', 'RELEASE')
    ui = next(r for r in area.regions if r.type == 'UI')
    scale = bpy.context.preferences.system.ui_scale
    x, y = ui.x + ui.width - int(11 * scale), ui.y + ui.height - int(184 * scale)
    print("S2M clicking the sidebar tab at", x, y, "region", ui.x, ui.y, ui.width, ui.height)
    win.event_simulate('MOUSEMOVE', 'NOTHING', x=x, y=y)
    win.event_simulate('LEFTMOUSE', 'PRESS', x=x, y=y)
    win.event_simulate('LEFTMOUSE', 'RELEASE', x=x, y=y)
    # Widen the sidebar: drag its left edge.
    y = ui.y + ui.height // 2
    win.event_simulate('MOUSEMOVE', 'NOTHING', x=ui.x + 2, y=y)
    win.event_simulate('LEFTMOUSE', 'PRESS', x=ui.x + 2, y=y)
    for k in range(1, 11):
        win.event_simulate('MOUSEMOVE', 'NOTHING', x=ui.x + 2 - 12 * k, y=y)
    win.event_simulate('LEFTMOUSE', 'RELEASE', x=ui.x - 118, y=y)
    scene.frame_set(20)
    bpy.app.timers.register(shoot, first_interval=2.0)


def shoot():
    with bpy.context.temp_override(window=bpy.context.window_manager.windows[0]):
        bpy.ops.screen.screenshot(filepath=out_png)
    import os
    os._exit(0)  # quit_blender would save a recovery file


bpy.app.timers.register(setup, first_interval=1.0)

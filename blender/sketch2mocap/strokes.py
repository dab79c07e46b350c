"""The figure drawn in the viewport, as the 2D strokes of a sketch2mocap query.

Strokes come from the scene's annotations (the Annotate tool) and from the active Grease
Pencil object, the layers that are visible, at the current frame. They are projected
through the active camera (the render frame is the canvas) or through the 3D view
(the region is the canvas), y down as the server reads a canvas. Strokes are sent
without parts: the server's stroke reader assigns spine, head, arms and legs by their
geometry, so they may be drawn in any order and direction.
"""

from bpy_extras import view3d_utils
from bpy_extras.object_utils import world_to_camera_view


class NothingDrawn(Exception):
    pass


NOTHING_DRAWN = ("Nothing drawn: draw the figure in the 3D view with the Annotate tool (or in a Grease Pencil "
                 "object), six strokes: spine, head, two arms, two legs, in any order")


def _frame_at(layer, current):
    """The layer's frame shown at `current`: the last keyframe at or before it (the first
    when all come later), as the viewport draws it."""
    shown = None
    for f in layer.frames:
        if f.frame_number <= current and (shown is None or f.frame_number >= shown.frame_number):
            shown = f
    return shown if shown is not None else (layer.frames[0] if len(layer.frames) else None)


def _layers_strokes(gp, matrix, current):
    out = []
    if gp is None:
        return out
    for layer in gp.layers:
        if layer.hide:
            continue
        frame = _frame_at(layer, current)
        if frame is None:
            continue
        for stroke in frame.strokes:
            pts = [matrix @ p.co for p in stroke.points]
            if len(pts) >= 2:
                out.append(pts)
    return out


def world_strokes(context):
    """The strokes in world space: annotations first, then the active Grease Pencil object's."""
    from mathutils import Matrix
    current = context.scene.frame_current
    strokes = _layers_strokes(context.scene.grease_pencil, Matrix.Identity(4), current)
    obj = context.active_object
    if obj is not None and obj.type == 'GPENCIL':
        strokes += _layers_strokes(obj.data, obj.matrix_world, current)
    return strokes


def projection(context, through):
    """(project(point) -> (x, y) or None, width, height, what) for through 'CAMERA', 'VIEW' or 'AUTO'.

    AUTO: the view when the command runs from a 3D view that is not looking through the
    camera, else the active camera."""
    scene = context.scene
    region = getattr(context, "region", None)
    rv3d = getattr(context, "region_data", None)
    has_view = region is not None and rv3d is not None and getattr(region, "type", "") == 'WINDOW'
    if through == 'AUTO':
        through = 'VIEW' if has_view and rv3d.view_perspective != 'CAMERA' else 'CAMERA'
    if through == 'VIEW':
        if not has_view:
            raise NothingDrawn("Search through the view needs a 3D view: run it from the sidebar, or choose the camera")
        w, h = region.width, region.height

        def project(p):
            q = view3d_utils.location_3d_to_region_2d(region, rv3d, p)
            return None if q is None else (q.x, h - q.y)
        return project, w, h, "the view"
    cam = scene.camera
    if cam is None:
        raise NothingDrawn("No active camera to look through: add one (Add > Camera) or search through the view")
    scale = scene.render.resolution_percentage / 100.0
    w = scene.render.resolution_x * scale
    h = scene.render.resolution_y * scale

    def project(p):
        q = world_to_camera_view(scene, cam, p)
        return None if q.z <= 0 else (q.x * w, (1.0 - q.y) * h)
    return project, w, h, "camera " + cam.name


def sketch(context, through='AUTO'):
    """The query's canvas and strokes: {"width", "height", "poses": [{"strokes": [...]}]}."""
    strokes = world_strokes(context)
    if not strokes:
        raise NothingDrawn(NOTHING_DRAWN)
    project, w, h, what = projection(context, through)
    out = []
    for s in strokes:
        pts = [project(p) for p in s]
        pts = [[round(x, 2), round(y, 2)] for (x, y) in (p for p in pts if p is not None)]
        if len(pts) >= 2:
            out.append({"points": pts})
    if not out:
        raise NothingDrawn("The strokes are all behind %s: draw the figure in front of it" % what)
    return {"width": round(w), "height": round(h), "poses": [{"strokes": out}]}, what

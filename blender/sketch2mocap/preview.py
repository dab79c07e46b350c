"""A picked result played in the 3D view: the clip's joints as a stick figure at the 3D cursor.

Drawn by a viewport draw handler (nothing is added to the scene); a timer advances it at
the clip's 30 frames per second, looping over the result's range."""

import time

import bpy

state = {"clip": None, "frames": [], "fps": 30.0, "first": 0, "last": 0, "bones": [], "started": 0.0,
         "handler": None, "origin": None}


def _to_blender(p):
    return (p[0], -p[2], p[1])


def frame_now():
    if not state["frames"]:
        return None
    n = state["last"] - state["first"] + 1
    return state["first"] + int((time.monotonic() - state["started"]) * state["fps"]) % max(n, 1)


def _draw():
    f = frame_now()
    if f is None:
        return
    import gpu
    from gpu_extras.batch import batch_for_shader
    frame = state["frames"][f]
    ox, oy, oz = state["origin"]
    first = state["frames"][state["first"]]
    px, py = first[0], -first[2]
    pts = [(frame[3 * j] - px + ox, -frame[3 * j + 2] - py + oy, frame[3 * j + 1] + oz) for j in range(len(frame) // 3)]
    coords = []
    for a, b in state["bones"]:
        coords += [pts[a], pts[b]]
    shader = gpu.shader.from_builtin('3D_UNIFORM_COLOR')
    batch = batch_for_shader(shader, 'LINES', {"pos": coords})
    gpu.state.line_width_set(3.0)
    shader.bind()
    shader.uniform_float("color", (1.0, 0.55, 0.1, 1.0))
    batch.draw(shader)
    gpu.state.line_width_set(1.0)


def _tick():
    if state["handler"] is None:
        return None
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            if area.type == 'VIEW_3D':
                area.tag_redraw()
    return 1.0 / 30.0


def start(clip, start_s, end_s, parents, origin):
    """Plays `clip` (the /api/clip answer) from start_s to end_s seconds, at `origin`."""
    state["clip"] = clip["name"]
    state["frames"] = clip["positions"]
    state["fps"] = float(clip["fps"])
    n = len(clip["positions"])
    state["first"] = max(0, min(n - 1, int(round(start_s * state["fps"]))))
    state["last"] = max(state["first"], min(n - 1, int(round(end_s * state["fps"]))))
    state["bones"] = [(p, j) for j, p in enumerate(parents) if p >= 0]
    state["started"] = time.monotonic()
    state["origin"] = tuple(origin)
    if bpy.app.background or state["handler"] is not None:
        return
    state["handler"] = bpy.types.SpaceView3D.draw_handler_add(_draw, (), 'WINDOW', 'POST_VIEW')
    bpy.app.timers.register(_tick)


def stop():
    if state["handler"] is not None:
        bpy.types.SpaceView3D.draw_handler_remove(state["handler"], 'WINDOW')
        state["handler"] = None
    state["clip"] = None
    state["frames"] = []

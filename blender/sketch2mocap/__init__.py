"""sketch2mocap for Blender: draw a stick figure in the 3D view, find motion-capture clips
that match it, and put the chosen ranges on an armature as an action.

It talks to `sketch2mocap serve DATABASE.s2m` on the loopback (docs/api.md)."""

bl_info = {
    "name": "sketch2mocap",
    "author": "sketch2mocap",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "3D Viewport > Sidebar > sketch2mocap",
    "description": "Find motion-capture clips by drawing a stick figure, and apply them to an armature",
    "category": "Animation",
}

import os
import tempfile

import bpy
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from . import client, preview, retarget, strokes

_cache = {}  # per server address: /api/skeleton's parents, /api/name_maps


# Results 2 to 4 of a search go to actions not yet shown when "Vary actions" is on
# (the server's "vary_actions"; docs/matching.md).
VARY_ACTIONS = 4


def server_url(context):
    return context.preferences.addons[__package__].preferences.server.rstrip("/")


def _skeleton_parents(url):
    key = ("parents", url)
    if key not in _cache:
        sk = client._request(url, "/api/skeleton")
        _cache[key] = [j["parent"] for j in sk["joints"]]
    return _cache[key]


class S2M_Preferences(bpy.types.AddonPreferences):
    bl_idname = __package__
    server: StringProperty(name="Server", default="http://127.0.0.1:8080",
                           description="Address of `sketch2mocap serve DATABASE.s2m` (on this machine)")

    def draw(self, context):
        self.layout.prop(self, "server")
        self.layout.label(text="Start the server: sketch2mocap serve DATABASE.s2m --port 8080")


class S2M_Result(bpy.types.PropertyGroup):
    clip: StringProperty()
    description: StringProperty()
    score: FloatProperty()
    # The server's estimate of the result's 3D pose error, degrees (error_estimate_deg);
    # -1 when the database has no error model (docs/matching.md).
    error: FloatProperty(default=-1.0)
    # Moved up by action variety to show another action the drawing may be ("promoted").
    promoted: BoolProperty(default=False)
    time: FloatProperty(description="The matched pose's time in the clip, seconds")
    duration: FloatProperty()
    yaw: FloatProperty()
    pitch: FloatProperty()
    use: BoolProperty(name="Use", description="Blend this result's range on Apply")


def _on_pick(self, context):
    if not (0 <= self.active < len(self.results)):
        return
    r = self.results[self.active]
    try:
        url = server_url(context)
        clip = client.clip(url, r.clip)
        preview.start(clip, r.time - self.window, r.time + self.window, _skeleton_parents(url),
                      context.scene.cursor.location)
        self.status = "Previewing %s at %.2f s" % (r.clip, r.time)
    except client.ServerError as e:
        self.status = str(e)


class S2M_State(bpy.types.PropertyGroup):
    results: CollectionProperty(type=S2M_Result)
    active: IntProperty(update=_on_pick)
    top: IntProperty(name="Results", default=10, min=1, max=100)
    text: StringProperty(name="Words", description="Only clips whose description holds these words (kick, walk)")
    vary: BoolProperty(name="Vary actions", default=True,
                       description="Results 2 to 4 go to the best matches of actions not yet shown, read from the "
                                   "clips' descriptions (as the sketch pad's \"vary actions\")")
    through: EnumProperty(name="Through", items=[
        ('AUTO', "Auto", "The 3D view, or the active camera when looking through it or run without a view"),
        ('CAMERA', "Camera", "The active camera: its render frame is the canvas"),
        ('VIEW', "View", "The 3D view the search runs from")], default='AUTO')
    window: FloatProperty(name="Window", default=1.0, min=0.05, max=30, unit='TIME_ABSOLUTE',
                          description="Seconds either side of the matched pose that Apply takes")
    status: StringProperty()


def _chosen_ranges(state):
    picked = [r for r in state.results if r.use]
    if not picked and 0 <= state.active < len(state.results):
        picked = [state.results[state.active]]
    return [{"clip": r.clip, "start": round(max(0.0, r.time - state.window), 4),
             "end": round(min(r.duration, r.time + state.window), 4)} for r in picked]


class S2M_OT_search(bpy.types.Operator):
    """Search the server's clips for the figure drawn in the view"""
    bl_idname = "sketch2mocap.search"
    bl_label = "Search"

    def execute(self, context):
        state = context.scene.sketch2mocap
        url = server_url(context)
        try:
            body, seen = strokes.sketch(context, state.through)
            db = client.database(url)
            body["top"] = state.top
            if state.text.strip():
                body["text"] = state.text.strip()
            if state.vary:
                body["vary_actions"] = VARY_ACTIONS
            answer = client.query(url, body)
        except (strokes.NothingDrawn, client.ServerError) as e:
            state.status = str(e)
            self.report({'ERROR'}, str(e))
            return {'CANCELLED'}
        durations = {c["name"]: c["duration"] for c in db["clips"]}
        preview.stop()
        state.results.clear()
        for r in answer["poses"][0]["results"]:
            item = state.results.add()
            item.clip, item.description, item.score = r["clip"], r.get("description", ""), r["score"]
            item.time, item.yaw, item.pitch = r["time"], r["yaw"], r["pitch"]
            estimate = r.get("error_estimate_deg")
            item.error = estimate if isinstance(estimate, (int, float)) else -1.0
            item.promoted = bool(r.get("promoted", False))
            item.duration = durations.get(r["clip"], r["time"])
        n = len(body["poses"][0]["strokes"])
        state.status = "%d strokes through %s: %d results from %s" % (n, seen, len(state.results), db["database"])
        self.report({'INFO'}, state.status)
        return {'FINISHED'}


def _import_bvh(text, context):
    """Blender's own BVH importer on the server's BVH: a new armature with our joint names."""
    import builtins
    import io_anim_bvh.import_bvh as import_bvh
    path = os.path.join(tempfile.mkdtemp(prefix="sketch2mocap-"), "sketch2mocap.bvh")
    with open(path, "w") as f:
        f.write(text)
    # Debian 12's Blender 3.4 runs Python 3.11, and its importer opens the file with mode
    # 'rU', which Python 3.11 refuses; the importer gets an open() without the 'U'.
    had = "open" in vars(import_bvh)
    old = vars(import_bvh).get("open")
    import_bvh.open = lambda file, mode='r', *a, **k: builtins.open(file, mode.replace('U', ''), *a, **k)
    try:
        before = set(bpy.data.objects)
        bpy.ops.import_anim.bvh(filepath=path, frame_start=context.scene.frame_start, update_scene_duration=True)
    finally:
        if had:
            import_bvh.open = old
        else:
            del import_bvh.open
        os.remove(path)
        os.rmdir(os.path.dirname(path))
    new = [o for o in bpy.data.objects if o not in before and o.type == 'ARMATURE']
    return new[0] if new else None


class S2M_OT_apply(bpy.types.Operator):
    """Blend the chosen results' ranges on the server and put them on the selected armature (when its bones follow Mixamo, CMU or sketch2mocap naming) or on a new one"""
    bl_idname = "sketch2mocap.apply"
    bl_label = "Apply"

    def execute(self, context):
        state = context.scene.sketch2mocap
        url = server_url(context)
        ranges = _chosen_ranges(state)
        if not ranges:
            self.report({'ERROR'}, "No result picked: search first, then pick one (or tick several)")
            return {'CANCELLED'}
        timeline = {"fps": context.scene.render.fps, "ranges": ranges}
        target = context.active_object
        onto = target is not None and target.type == 'ARMATURE' and target.select_get()
        try:
            client.database(url)
            if onto:
                try:
                    name, heads, tails = retarget.choose_map(target, _name_maps(url))
                    how = "%s names" % name
                except retarget.MapError as shipped:
                    # No shipped map: the indexer's own, from the bones' names and places.
                    try:
                        name, heads, tails = retarget.map_from_server(client.rig_map(url, retarget.bones_json(target)))
                    except client.ServerError as e:
                        raise retarget.MapError("%s; the server could not map it either: %s" % (shipped, e))
                    how = "the indexer's map, %s" % name
                anim = client.blend_positions(url, timeline)
                action = retarget.retarget(target, anim["joints"], anim["positions"],
                                           {b: j for j, b in heads.items()}, {b: j for j, b in tails.items()},
                                           context.scene.frame_start)
                what = "retargeted onto '%s' (%s)" % (target.name, how)
            else:
                arm = _import_bvh(client.blend_bvh(url, timeline), context)
                action = arm.animation_data.action
                what = "on the new armature '%s'" % arm.name
        except (client.ServerError, retarget.MapError) as e:
            state.status = str(e)
            self.report({'ERROR'}, str(e))
            return {'CANCELLED'}
        first, last = action.frame_range
        context.scene.frame_end = max(context.scene.frame_end, int(last))
        state.status = "%d range(s), %d frames, %s" % (len(ranges), int(last - first) + 1, what)
        self.report({'INFO'}, state.status)
        return {'FINISHED'}


def _name_maps(url):
    key = ("maps", url)
    if key not in _cache:
        _cache[key] = client.name_maps(url)
    return _cache[key]


class S2M_OT_stop_preview(bpy.types.Operator):
    """Stop playing the picked result"""
    bl_idname = "sketch2mocap.stop_preview"
    bl_label = "Stop preview"

    def execute(self, context):
        preview.stop()
        context.scene.sketch2mocap.status = ""
        return {'FINISHED'}


class S2M_UL_results(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        row = layout.row(align=True)
        row.prop(item, "use", text="")
        row.label(text=item.clip + (" (varied)" if item.promoted else ""))
        row.label(text="%.3f" % item.score if item.error < 0 else "%.3f ~%.0f\u00b0" % (item.score, item.error))


class S2M_PT_panel(bpy.types.Panel):
    bl_label = "sketch2mocap"
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "sketch2mocap"

    def draw(self, context):
        state = context.scene.sketch2mocap
        col = self.layout.column()
        col.label(text="Draw the figure: Annotate tool")
        row = col.row(align=True)
        row.prop(state, "through", expand=True)
        row = col.row(align=True)
        row.prop(state, "top")
        row.prop(state, "text", text="")
        col.prop(state, "vary")
        col.operator(S2M_OT_search.bl_idname, icon='VIEWZOOM')
        col.template_list("S2M_UL_results", "", state, "results", state, "active", rows=5)
        if 0 <= state.active < len(state.results):
            r = state.results[state.active]
            box = col.box()
            box.label(text="%s at %.2f s, score %.3f" % (r.clip, r.time, r.score))
            if r.error >= 0:
                box.label(text="estimated pose error %.0f degrees" % r.error)
            box.label(text="camera yaw %.0f, pitch %.0f" % (r.yaw, r.pitch))
            for line in _wrap(r.description, 34):
                box.label(text=line)
        col.prop(state, "window")
        row = col.row(align=True)
        row.operator(S2M_OT_apply.bl_idname, icon='ARMATURE_DATA')
        row.operator(S2M_OT_stop_preview.bl_idname, icon='PAUSE', text="")
        obj = context.active_object
        col.label(text=("Onto: " + obj.name) if obj is not None and obj.type == 'ARMATURE' and obj.select_get()
                  else "Onto: a new armature")
        if state.status:
            for line in _wrap(state.status, 30):
                col.label(text=line)


def _wrap(text, width):
    lines, line = [], ""
    for word in text.split():
        if line and len(line) + 1 + len(word) > width:
            lines.append(line)
            line = word
        else:
            line = (line + " " + word).strip()
    return lines + ([line] if line else [])


classes = (S2M_Preferences, S2M_Result, S2M_State, S2M_OT_search, S2M_OT_apply, S2M_OT_stop_preview,
           S2M_UL_results, S2M_PT_panel)


def register():
    for c in classes:
        bpy.utils.register_class(c)
    bpy.types.Scene.sketch2mocap = bpy.props.PointerProperty(type=S2M_State)


def unregister():
    preview.stop()
    del bpy.types.Scene.sketch2mocap
    for c in reversed(classes):
        bpy.utils.unregister_class(c)

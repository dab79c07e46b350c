"""sketch2mocap: find motion capture by drawing a stick figure, from Python.

The engine of the ``sketch2mocap`` program (a C++ library) with numpy arrays::

    import sketch2mocap as s2m
    db = s2m.index(["data/sample"], "sample.s2m")     # or s2m.open("sample.s2m")
    result = db.search("data/sketches/walk.json", top=5)
    print(result[0].clip, result[0].score, result[0].projection.shape)

Every search goes through the program's own readers and search, so its results are the
ones ``sketch2mocap query DB SKETCH --json`` prints. Joints are the 21 of the standard
skeleton, in JOINT_NAMES order; positions are metres with y up; canvas points (sketches,
overlays) have y down, as drawn; angles are degrees. docs/python.md has a worked example.
"""

import os as _os
import warnings as _warnings

import numpy as _np

from ._errors import InputError, UsageError, usage as _usage

# The libraries a command loads on demand (FBX, glTF and Collada input; drawings on paper)
# lie beside the module; point the loaders at them unless the environment already does.
_here = _os.path.dirname(_os.path.abspath(__file__))
for _variable, _file in (("S2M_ASSIMP_LIBRARY", "libs2m_assimp.so"), ("S2M_IMAGE_LIBRARY", "libs2m_image.so")):
    if not _os.environ.get(_variable) and _os.path.exists(_os.path.join(_here, _file)):
        _os.environ[_variable] = _os.path.join(_here, _file)

from . import _core  # noqa: E402
from ._core import (  # noqa: E402
    JOINT_NAMES,
    MAX_TOP,
    PARENTS,
    POSITION_STEP,
    Clip,
    ClipResult,
    Database,
    Hit,
    Motion,
    SearchResult,
    __version__,
    open,
)

for _class in (Clip, ClipResult, Database, Hit, Motion, SearchResult):
    _class.__module__ = __name__  # help() and repr() name the package, not _core
open.__module__ = __name__

__all__ = [
    "open", "index", "blend", "evaluate", "Database", "Clip", "SearchResult", "Hit", "ClipResult", "Motion",
    "InputError", "UsageError", "RejectedFileWarning", "IndexNote",
    "JOINT_NAMES", "PARENTS", "POSITION_STEP", "MAX_TOP", "__version__",
]

# The command line's defaults (app/matching.h, engine/search/search.h, indexer/collection.h).
_D = {k: round(v, 6) if isinstance(v, float) else v for k, v in _core._defaults().items()}


class RejectedFileWarning(UserWarning):
    """index() could not read a file; the message is the reader's (file:line: why)."""


class IndexNote(UserWarning):
    """What index() wants a user to know about how a file was read (a unit assumed, a bone repaired)."""


# ---- queries ---------------------------------------------------------------------------

def _joints_pose(joints, where):
    """One key pose given as joints: a dict name: (x, y) or a (21, 2) array (NaN rows: not drawn)."""
    if isinstance(joints, dict):
        return {"joints": {str(name): _np.asarray(p, dtype=_np.float64).tolist() for name, p in joints.items()}}
    a = _np.asarray(joints, dtype=_np.float64)
    if a.shape != (len(JOINT_NAMES), 2):
        raise _usage(where, f"must be a (21, 2) array of canvas points in JOINT_NAMES order (a row of NaN: not "
                            f"drawn) or a dict joint name: (x, y); has shape {a.shape}")
    return {"joints": {JOINT_NAMES[j]: a[j].tolist() for j in range(len(JOINT_NAMES)) if _np.isfinite(a[j]).all()}}


def _strokes_pose(strokes, where):
    """One key pose given as strokes: a list of (n, 2) arrays or {"part", "points"} dicts, or a dict part: points."""
    if isinstance(strokes, dict):
        items = [{"part": part, "points": points} for part, points in strokes.items()]
    else:
        items = [s if isinstance(s, dict) else {"points": s} for s in strokes]
    out = []
    for k, s in enumerate(items):
        points = _np.asarray(s.get("points"), dtype=_np.float64)
        if points.ndim != 2 or points.shape[1] != 2:
            raise _usage(f"{where}[{k}]",
                         f"must be an (n, 2) array of canvas points (y down); has shape {points.shape}")
        stroke = {"points": points.tolist()}
        if s.get("part") is not None:
            stroke["part"] = s["part"]
        out.append(stroke)
    if not out:
        raise _usage(where, "give at least one stroke")
    return {"strokes": out}


def _as_query(query, joints, strokes, width, height, where):
    """The query as _core._search takes it: a path (str) or a dict in the query JSON format."""
    if sum(x is not None for x in (query, joints, strokes)) != 1:
        raise _usage(where, "give one of query (a dict in the query JSON format, or a file), joints= or strokes=")
    if query is not None:
        if isinstance(query, (str, _os.PathLike)):
            return _os.fspath(query), _os.fspath(query)
        if not isinstance(query, dict):
            raise _usage(where, f"must be a dict in the query JSON format or a path, not {type(query).__name__}")
        if "poses" not in query and ("joints" in query or "strokes" in query):  # keyword form in search_many
            q = dict(query)
            return _as_query(None, q.pop("joints", None), q.pop("strokes", None), q.pop("width", None),
                             q.pop("height", None), where)
        return query, where
    out = {}
    if width is not None:
        out["width"] = width
    if height is not None:
        out["height"] = height
    if joints is not None:
        several = (isinstance(joints, (list, tuple)) and joints and isinstance(joints[0], dict)) or (
            not isinstance(joints, dict) and _np.ndim(joints) == 3)
        poses = list(joints) if several else [joints]
        out["poses"] = [_joints_pose(p, f"{where}.joints" + (f"[{i}]" if several else "")) for i, p in enumerate(poses)]
        return out, "joints"
    out["poses"] = [_strokes_pose(strokes, "strokes")]
    return out, "strokes"


def _request(top, all_snapshots, text, vary_actions, time_sigma, curve_weight, curve_window):
    return dict(top=top, all_snapshots=all_snapshots, text=text, vary_actions=vary_actions, time_sigma=time_sigma,
                curve_weight=curve_weight, curve_window=curve_window)


def _engine(backend, cost, iterations, shrink, pitch_range, consensus, consensus_margin, diversity, calibration, ann,
            ann_index, ann_neighbours, ann_checks):
    return dict(backend=backend, cost=cost, iterations=iterations, shrink=shrink, pitch_range=tuple(pitch_range),
                consensus=consensus, consensus_margin=consensus_margin, diversity=diversity,
                calibration=None if calibration is None else _os.fspath(calibration), ann=ann,
                ann_index=None if ann_index is None else _os.fspath(ann_index), ann_neighbours=ann_neighbours,
                ann_checks=ann_checks)


def _search(self, query=None, *, joints=None, strokes=None, width=None, height=None, top=_D["top"],
            all_snapshots=False, text=None, vary_actions=0, time_sigma=_D["time_sigma"],
            curve_weight=_D["curve_weight"], curve_window=_D["curve_window"], backend=_D["backend"],
            cost=_D["cost"], iterations=_D["iterations"], shrink=_D["shrink"], pitch_range=_D["pitch_range"],
            consensus=_D["consensus"], consensus_margin=_D["consensus_margin"], diversity=_D["diversity"],
            calibration=None, ann=False, ann_index=None, ann_neighbours=_D["ann_neighbours"],
            ann_checks=_D["ann_checks"]):
    """Finds the clips whose poses look like a sketch, as ``sketch2mocap query DB SKETCH --json`` does.

    Give the sketch one way:
      query      a dict in the query JSON format (README.md, "File formats": "poses" of "strokes" or
                 "joints", optional "curves"), or the path of a query file;
      joints=    a (21, 2) array of canvas points (x right, y down) in JOINT_NAMES order, a row of NaN
                 for a joint not drawn, or a dict joint name: (x, y) (at least pelvis and collar);
                 several key poses as a (P, 21, 2) array or a list of dicts;
      strokes=   a list of (n, 2) arrays of canvas points, whose parts are recognised from the
                 figure's shape, or of {"part": "left_arm", "points": ...} dicts, or a dict part: points.
    width, height: the canvas (optional, as the JSON's).

    The request, as query's flags: top (results, 1 to MAX_TOP), all_snapshots (every snapshot, not the
    best of each clip), text (words every clip searched must contain), vary_actions (places 2 to N go to
    other actions; 0: off), time_sigma, curve_weight, curve_window (queries of several key poses or curves).

    Matching, as the MATCHING flags: backend ("auto", "cpu", "vulkan", "reference"), cost ("points",
    "angle"), iterations, shrink, pitch_range (degrees), consensus, consensus_margin, diversity,
    calibration (the error model's file; None: DATABASE.calibration.json when it exists; "none": off),
    ann, ann_index, ann_neighbours, ann_checks. Each setting's search is made on its first query and kept.

    Returns a SearchResult: a sequence of Hit (one key pose) or ClipResult (several key poses or
    curves), best first. The GIL is released while the engine searches. Raises InputError (the file or
    "query", "joints", "strokes" and the field at fault) for a query the engine cannot read, UsageError
    for a keyword out of its range.
    """
    q, origin = _as_query(query, joints, strokes, width, height, "query")
    return _core._search(self, [q], [origin],
                         _request(top, all_snapshots, text, vary_actions, time_sigma, curve_weight, curve_window),
                         _engine(backend, cost, iterations, shrink, pitch_range, consensus, consensus_margin,
                                 diversity, calibration, ann, ann_index, ann_neighbours, ann_checks))[0]


def _search_many(self, queries, *, top=_D["top"], all_snapshots=False, text=None, vary_actions=0,
                 time_sigma=_D["time_sigma"], curve_weight=_D["curve_weight"], curve_window=_D["curve_window"],
                 backend=_D["backend"], cost=_D["cost"], iterations=_D["iterations"], shrink=_D["shrink"],
                 pitch_range=_D["pitch_range"], consensus=_D["consensus"], consensus_margin=_D["consensus_margin"],
                 diversity=_D["diversity"], calibration=None, ann=False, ann_index=None,
                 ann_neighbours=_D["ann_neighbours"], ann_checks=_D["ann_checks"]):
    """Searches a batch of queries with one setting; returns a list of SearchResult in their order.

    Each query is a dict in the query JSON format, the path of a query file, a (21, 2) joints array
    (as search's joints=), or a dict of search's keywords {"joints": ...} or {"strokes": ..., "width": ...}.
    The keywords are search()'s. Every query is read first (an unreadable one raises InputError naming
    "queries[i]" or its file, before any search); then the searches run one after another, each on every
    core, with the GIL released for the whole batch, so other Python threads run meanwhile.
    """
    items, origins = [], []
    for i, q in enumerate(queries):
        where = f"queries[{i}]"
        if isinstance(q, (dict, str, _os.PathLike)):
            item, origin = _as_query(q, None, None, None, None, where)
        else:
            item, origin = _as_query(None, q, None, None, None, where)
        items.append(item)
        origins.append(where if origin in ("joints", "strokes") else origin)
    return _core._search(self, items, origins,
                         _request(top, all_snapshots, text, vary_actions, time_sigma, curve_weight, curve_window),
                         _engine(backend, cost, iterations, shrink, pitch_range, consensus, consensus_margin,
                                 diversity, calibration, ann, ann_index, ann_neighbours, ann_checks))


_search.__name__ = _search.__qualname__ = "search"
_search_many.__name__ = _search_many.__qualname__ = "search_many"
Database.search = _search
Database.search_many = _search_many


def _database(db, check):
    return db if isinstance(db, Database) else open(db, check)


# ---- index, blend, evaluate ------------------------------------------------------------

def index(paths, out, *, resample="angle", snapshot_rate=_D["snapshot_rate"], angle_threshold=_D["angle_threshold"],
          time_threshold=_D["time_threshold"], fps=_D["fps"], map=None, units="auto", skeleton=None,
          descriptions=None, jobs=0, strict=False, progress=None, ann=False, ann_algorithm="kdtree",
          ann_yaws=_D["ann_yaws"], ann_pitches=_D["ann_pitches"], ann_run=_D["ann_run"],
          ann_max_run=_D["ann_max_run"], ann_trees=_D["ann_trees"], ann_branching=_D["ann_branching"]):
    """Reads motion files into one database file, as ``sketch2mocap index PATHS -o OUT`` does; returns it opened.

    paths: motion files (.amc with their .asf, .bvh, .fbx, .gltf, .glb, .dae) and folders, searched
    recursively (a str or a list). The keywords are index's flags: resample ("angle": Algorithm 2, or
    "time": Algorithm 1), snapshot_rate, angle_threshold (degrees), time_threshold (seconds), fps (of AMC
    files), map (a JSON name map), units ("auto", "m", "dm", "cm", "mm", "inch", "cmu"), skeleton (ASF for
    AMC files without one), descriptions (a "<clip> <description>" file), jobs (worker threads, 0: every
    core), strict (raise, writing nothing, when a file is rejected), ann and the ann_* keywords (also build
    the FLANN candidate index OUT.ann).

    progress: a callable progress(files_done, files_total, frames_done), called as files finish (from the
    indexing threads, one call at a time, with the GIL); an exception it raises stops the calls and is
    raised when the indexing is done.

    A rejected file is a RejectedFileWarning, a note on how a file was read an IndexNote (warnings).
    Raises InputError when nothing could be indexed, or with strict=True when a file was rejected.
    """
    if isinstance(paths, (str, _os.PathLike)):
        paths = [paths]
    settings = dict(resample=resample, snapshot_rate=snapshot_rate, angle_threshold=angle_threshold,
                    time_threshold=time_threshold, fps=fps, map=map, units=units, skeleton=skeleton,
                    descriptions=descriptions, jobs=jobs, strict=strict, ann=ann, ann_algorithm=ann_algorithm,
                    ann_yaws=ann_yaws, ann_pitches=ann_pitches, ann_run=ann_run, ann_max_run=ann_max_run,
                    ann_trees=ann_trees, ann_branching=ann_branching)
    settings = {k: _os.fspath(v) if isinstance(v, _os.PathLike) else v for k, v in settings.items()}
    report = _core._index([_os.fspath(p) for p in paths], _os.fspath(out), settings, progress)
    for _file, reason in report["rejected"]:
        _warnings.warn(f"rejected {reason}", RejectedFileWarning, stacklevel=2)
    said = set()
    for _clip, file, text in report["notes"]:
        if (file, text) not in said:
            said.add((file, text))
            _warnings.warn(f"{file}: {text}", IndexNote, stacklevel=2)
    return open(out)


def blend(db, ranges, *, fps=None, transition=None, skeleton=None, bind_pose=None, top=3, window=1.0):
    """Merges clip ranges into one Motion, as ``sketch2mocap blend`` does (Motion.to_bvh writes its BVH).

    db: a Database or a database file. ranges, one of:
      a list of ranges, each "NAME", "NAME:START-END" or either with "@AT" (blend's --clip: seconds, or
        frames as "180f"), a dict {"clip", "start", "end", "at"} (the timeline JSON's), or a tuple
        (clip, start, end) or (clip, start, end, at);
      a dict in the timeline JSON format ({"ranges": [...], "fps": ..., ...}: blend --timeline);
      a SearchResult: the first `top` results of each key pose, `window` seconds either side of each
        match, the camera the first result's (blend --from-query).
    fps (default 30), transition (seconds of overlap of ranges without "at", default 0.4), skeleton (the
    clip whose bone lengths the output has; default the first range's) and bind_pose ("rest" or "mean")
    win over the timeline's settings, as blend's flags do. Raises InputError naming the range at fault.
    """
    db = _database(db, "all")
    query_json = None
    if isinstance(ranges, SearchResult):
        query_json, ranges = ranges.to_json(), None
    elif isinstance(ranges, str) or (isinstance(ranges, tuple) and ranges and
                                     not isinstance(ranges[0], (str, dict, tuple))):
        ranges = [ranges]  # one range
    if isinstance(ranges, (list, tuple)):
        ranges = [dict(zip(("clip", "start", "end", "at"), r)) if isinstance(r, tuple) else r for r in ranges]
    settings = dict(fps=fps, transition=transition, skeleton=skeleton, bind_pose=bind_pose, top=top, window=window)
    return _core._blend(db, ranges, query_json, settings)


def evaluate(db, *, queries=1000, cost="both", seed=1, leave_out=None, subject_of=None, poses="random",
             input="joints", jitter=None, extremity_jitter=None, distort=None, wobble=None, end_error=None,
             foreshortening=None, head_circle=None, inward=None, limbs_from_trunk=False, drop=None, unnamed=False,
             ground=False, ground_weight=None, with_curve=None, curve_duration=None, curve_weight=None,
             curve_window=None, vary_actions=0, key_poses=1, key_pose_gap=None, hub_weight=None, hub_references=None,
             calibrate=False, trace=None, dump=None, backend=_D["backend"], iterations=_D["iterations"],
             shrink=_D["shrink"],
             pitch_range=_D["pitch_range"], consensus=_D["consensus"], consensus_margin=_D["consensus_margin"],
             diversity=_D["diversity"], ann=False, ann_index=None, ann_neighbours=_D["ann_neighbours"],
             ann_checks=_D["ann_checks"]):
    """The method's accuracy test, as ``sketch2mocap eval DB --json``: returns its JSON as a dict.

    The keywords are eval's flags (README.md, "Commands"; eval --help says what each does), with the
    same defaults; None leaves the command's default. Lists (jitter, wobble, leave_out, poses, drop)
    are Python lists or the flags' comma-separated strings. leave_out: "each" or subjects ("05,16").
    input: "joints", "strokes" or "image"; jitter and extremity_jitter apply to joints, wobble,
    end_error, foreshortening, head_circle, inward, ground, ground_weight, limbs_from_trunk, drop and
    unnamed to strokes (a UsageError otherwise). key_poses=2 also draws the pose key_pose_gap
    seconds later and ranks clips by both. calibrate writes DATABASE.calibration.json (the
    error model later searches read); trace and dump write eval's CSV and JSON-lines files.
    The JSON's "seconds" is this run's time. The GIL is released while the test runs.
    """
    db = _database(db, "all")
    settings = dict(queries=queries, cost=cost, seed=seed, leave_out=leave_out, subject_of=subject_of, poses=poses,
                    input=input, jitter=jitter, extremity_jitter=extremity_jitter, distort=distort, wobble=wobble,
                    end_error=end_error, foreshortening=foreshortening, head_circle=head_circle, inward=inward,
                    limbs_from_trunk=limbs_from_trunk, drop=drop, unnamed=unnamed, ground=ground,
                    ground_weight=ground_weight, with_curve=with_curve, curve_duration=curve_duration,
                    curve_weight=curve_weight, curve_window=curve_window, vary_actions=vary_actions,
                    key_poses=key_poses, key_pose_gap=key_pose_gap,
                    hub_weight=hub_weight, hub_references=hub_references, calibrate=calibrate, trace=trace,
                    dump=dump)
    matching = _engine(backend, "points", iterations, shrink, pitch_range, consensus, consensus_margin, diversity,
                       None, ann, ann_index, ann_neighbours, ann_checks)
    del matching["cost"]  # evaluate's cost is the rows' (points, angle or both)
    settings.update(matching)
    return _core._evaluate(db, settings)

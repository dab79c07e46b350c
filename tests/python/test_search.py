"""db.search against `sketch2mocap query --json`: the same results, field by field."""

import json
import threading
import time

import numpy as np
import pytest

import sketch2mocap as s2m
from conftest import SKETCHES, cli_json

# JSON key of a result -> the Hit attribute holding it (the others are named alike).
HIT_FIELDS = {"consensus_deg": "consensus", "error_estimate_deg": "error_estimate"}
OPTIONAL = {"consensus_deg", "time_weight", "promoted"}  # absent from some results' JSON: the attribute is None


def strip_times(j):
    """The JSON without its timings (they differ from run to run)."""
    if isinstance(j, dict):
        return {k: strip_times(v) for k, v in j.items() if k != "milliseconds"}
    if isinstance(j, list):
        return [strip_times(v) for v in j]
    return j


def check_hit(hit, expected, where):
    for key, value in expected.items():
        if key in ("joints2d", "overlay"):
            continue
        attribute = HIT_FIELDS.get(key, key)
        assert hasattr(hit, attribute), f"{where}: the JSON's {key!r} has no attribute on Hit"
        assert getattr(hit, attribute) == value, f"{where}.{key}: {getattr(hit, attribute)!r} != {value!r}"
    for key in OPTIONAL:
        if key not in expected:
            assert getattr(hit, HIT_FIELDS.get(key, key)) is None, f"{where}: {key} should be None"


def check_result(result, expected):
    """Every result of every key pose, and the combined ranking, against the CLI's JSON."""
    assert result.backend == expected["backend"]
    assert len(result.poses) == len(expected["poses"])
    for p, pose in enumerate(expected["poses"]):
        assert len(result.poses[p]) == len(pose["results"])
        for i, r in enumerate(pose["results"]):
            check_hit(result.poses[p][i], r, f"poses[{p}].results[{i}]")
    assert result.combined == ("results" in expected)
    if not result.combined:
        assert list(result) == list(result.poses[0]) or [h.snapshot for h in result] == [
            h.snapshot for h in result.poses[0]]
        return
    assert len(result) == len(expected["results"])
    for i, r in enumerate(expected["results"]):
        c = result[i]
        where = f"results[{i}]"
        for key in ("rank", "clip", "description", "action", "score", "pose_score", "curve_score", "curves"):
            assert getattr(c, key) == r[key], f"{where}.{key}: {getattr(c, key)!r} != {r[key]!r}"
        assert set(r) <= {"rank", "clip", "description", "action", "score", "pose_score", "curve_score", "poses",
                          "curves"}, f"{where}: new JSON fields {set(r)}"
        assert len(c.poses) == len(r["poses"])
        for j, x in enumerate(r["poses"]):
            check_hit(c.poses[j], {k: v for k, v in x.items() if k != "pose"}, f"{where}.poses[{j}]")
            assert c.poses[j].pose == x["pose"]


@pytest.mark.parametrize("sketch", SKETCHES, ids=lambda p: p.stem)
def test_same_results_as_query(sample, sample_path, sketch):
    expected = cli_json("query", sample_path, sketch, "--top", 10, "--json")
    result = sample.search(str(sketch), top=10)
    check_result(result, expected)
    assert result[0].clip == (expected["results"] if result.combined else expected["poses"][0]["results"])[0]["clip"]
    # The whole JSON, as `query --json` prints it, but for the timings.
    assert strip_times(result.to_json()) == strip_times(expected)
    # The sketch as a dict in the JSON format reads the same.
    as_dict = sample.search(json.loads(sketch.read_text()), top=10)
    check_result(as_dict, expected)


@pytest.mark.parametrize("flags,keywords", [
    (["--vary-actions", 4], dict(vary_actions=4)),
    (["--text", "walk run"], dict(text="walk run")),
    (["--all-snapshots", "--top", 25], dict(all_snapshots=True, top=25)),
    (["--cost", "angle", "--consensus", 0], dict(cost="angle", consensus=0)),
    (["--backend", "reference", "--iterations", 3, "--pitch-range", "-5,40"],
     dict(backend="reference", iterations=3, pitch_range=(-5, 40))),
])
def test_flags_as_keywords(sample, sample_path, flags, keywords):
    sketch = SKETCHES[[p.stem for p in SKETCHES].index("walk")]
    expected = cli_json("query", sample_path, sketch, "--json", *flags)
    result = sample.search(str(sketch), **keywords)
    check_result(result, expected)
    assert strip_times(result.to_json()) == strip_times(expected)


def test_joints_and_strokes_inputs(sample):
    sketch = json.loads(SKETCHES[[p.stem for p in SKETCHES].index("walk")].read_text())
    by_file = sample.search(sketch, top=5)
    # The strokes as numpy arrays, with and without their parts.
    strokes = sketch["poses"][0]["strokes"]
    named = sample.search(strokes=[{"part": s["part"], "points": np.array(s["points"])} for s in strokes], top=5,
                          width=sketch["width"], height=sketch["height"])
    assert [(h.clip, h.frame, h.score) for h in named] == [(h.clip, h.frame, h.score) for h in by_file]
    unnamed = sample.search(strokes=[np.array(s["points"]) for s in strokes], top=5)
    assert unnamed[0].clip == by_file[0].clip
    # The 2D skeleton the strokes were read into, as a (21, 2) array and as a dict: the same search.
    skeleton = by_file.to_json(projections=True)["poses"][0]["sketch"]
    joints = np.full((21, 2), np.nan)
    for name, point in skeleton.items():
        joints[s2m.JOINT_NAMES.index(name)] = point
    from_array = sample.search(joints=joints, top=5)
    from_dict = sample.search(joints=skeleton, top=5)
    from_json = sample.search({"poses": [{"joints": skeleton}]}, top=5)
    assert [(h.clip, h.frame, h.score, h.yaw) for h in from_array] == [(h.clip, h.frame, h.score, h.yaw)
                                                                      for h in from_json]
    assert [(h.clip, h.frame, h.score) for h in from_dict] == [(h.clip, h.frame, h.score) for h in from_json]
    assert from_array[0].clip == by_file[0].clip
    # Two key poses as a (2, 21, 2) array: a combined ranking.
    both = sample.search(joints=np.stack([joints, joints]), top=3)
    assert both.combined and len(both) == 3 and len(both[0].poses) == 2


def test_search_many_equals_search(sample):
    queries = [str(p) for p in SKETCHES]
    many = sample.search_many(queries, top=4)
    assert len(many) == len(queries)
    for q, r in zip(queries, many):
        one = sample.search(q, top=4)
        assert strip_times(r.to_json()) == strip_times(one.to_json())


def test_search_many_releases_the_gil(sample):
    """A second Python thread keeps running while search_many works (500 searches of the walk)."""
    sketch = str(SKETCHES[[p.stem for p in SKETCHES].index("walk")])
    queries = [sketch] * 500
    sample.search(sketch)  # the searcher made, so the batch is searches only
    count, stop = [0], threading.Event()

    def spin():
        while not stop.is_set():
            count[0] += 1

    spinner = threading.Thread(target=spin)
    spinner.start()
    try:
        time.sleep(0.05)
        start = time.perf_counter()
        before = count[0]
        results = sample.search_many(queries)
        during = count[0] - before
        seconds = time.perf_counter() - start
    finally:
        stop.set()
        spinner.join()
    assert len(results) == len(queries)
    # Holding the GIL, the spinner could not have counted at all in the call (it would get
    # it back only between bytecodes of this thread, and the call is one).
    assert during > 1000, f"the other thread counted {during} times in {seconds:.3f} s of search_many"


def test_result_objects(sample):
    r = sample.search(str(SKETCHES[0]), top=3)
    assert len(r) == 3 and isinstance(r[0], s2m.Hit) and r[-1].rank == 3
    assert "Hit 1" in repr(r[0]) and "SearchResult" in repr(r)
    assert [h.rank for h in r] == [1, 2, 3]
    assert r.milliseconds >= 0 and r.clips_searched == sample.clip_count

"""The arrays: shapes, dtypes and values against the program's JSON (info, query, serve) and the engine's decoding."""

import gc
import json
import re
import subprocess
import urllib.request

import numpy as np
import pytest

import sketch2mocap as s2m
from conftest import APP, ROOT, SKETCHES, cli_json, run


def test_clips_match_info(sample, sample_path):
    info = cli_json("info", sample_path, "--json")
    assert (sample.clip_count, sample.frame_count, sample.snapshot_count) == (
        info["clip_count"], info["frame_count"], info["snapshot_count"])
    assert len(sample) == info["snapshot_count"]
    assert sample.generator == info["generator"]
    assert sample.resample == info["resample"]
    assert sample.sections == info["sections"]
    assert len(sample.clips) == len(info["clips"])
    for clip, c in zip(sample.clips, info["clips"]):
        ours = (clip.name, clip.source, clip.description, clip.fps, clip.frames, clip.duration, clip.snapshot_count)
        assert ours == (c["name"], c["source"], c["description"], c["fps"], c["frames"], c["duration_s"],
                        c["snapshots"])
        assert sample.clip(clip.name).index == clip.index
    walk = sample.clip("walk")
    assert walk.action == "walk" and "walk" in repr(walk)


def test_snapshot_arrays(sample, sample_path):
    n = sample.snapshot_count
    pos, steps = sample.snapshot_positions, sample.snapshot_steps
    assert pos.shape == (n, 20, 3) and pos.dtype == np.float32
    assert steps.shape == (n, 20, 3) and steps.dtype == np.int16 and not steps.flags.writeable
    for name, dtype in (("snapshot_clip", np.int32), ("snapshot_frame", np.int32), ("snapshot_time", np.float32)):
        a = getattr(sample, name)
        assert a.shape == (n,) and a.dtype == dtype and not a.flags.writeable, name
    # The copy decodes the steps; snapshot_pose is the engine's own decoding (SnapshotDb::pose).
    assert np.array_equal(pos, steps.astype(np.float32) * np.float32(s2m.POSITION_STEP))
    for s in range(n):
        pose = sample.snapshot_pose(s)
        assert pose.shape == (21, 3) and not pose[0].any()
        assert np.array_equal(pose[1:], pos[s])
    # Each clip's snapshots are contiguous and name it.
    for clip in sample.clips:
        part = slice(clip.first_snapshot, clip.first_snapshot + clip.snapshot_count)
        assert (sample.snapshot_clip[part] == clip.index).all()
        assert np.allclose(sample.snapshot_time[part], sample.snapshot_frame[part] / clip.fps)
    # Against the program's answers: each result's snapshot, frame and time.
    for sketch in SKETCHES:
        for pose in cli_json("query", sample_path, sketch, "--json", "--top", 8)["poses"]:
            for r in pose["results"]:
                s = r["snapshot"]
                assert sample.clips[sample.snapshot_clip[s]].name == r["clip"]
                assert sample.snapshot_frame[s] == r["frame"]
                assert float(sample.snapshot_time[s]) == r["time"]


def test_steps_are_a_view_that_keeps_the_database(sample_path):
    db = s2m.open(sample_path)
    steps = db.snapshot_steps
    assert np.shares_memory(steps, db.snapshot_steps)  # the mapping itself, not a copy
    copy = steps.copy()
    with pytest.raises(ValueError):
        steps[0, 0, 0] = 1  # read-only
    del db
    gc.collect()
    assert np.array_equal(steps, copy)  # still mapped: the view holds the database


def test_clip_poses(sample):
    for clip in sample.clips:
        positions, rotations = sample.clip_poses(clip.name)
        assert positions.shape == (clip.frames, 21, 3) and positions.dtype == np.float32
        assert rotations.shape == (clip.frames, 21, 4) and rotations.dtype == np.float32
        assert np.allclose(np.linalg.norm(rotations, axis=2), 1, atol=1e-5)
        # A snapshot is its frame's pose less the pelvis, to half a step (and float rounding).
        for s in range(clip.first_snapshot, clip.first_snapshot + clip.snapshot_count):
            f = sample.snapshot_frame[s]
            assert np.allclose(positions[f, 1:] - positions[f, 0], sample.snapshot_positions[s],
                               atol=s2m.POSITION_STEP / 2 + 2e-6)
    by_index, _ = sample.clip_poses(0)
    by_clip, _ = sample.clip_poses(sample.clips[0])
    assert np.array_equal(by_index, by_clip)


@pytest.fixture(scope="module")
def server(sample_path):
    """`sketch2mocap serve` on the sample, on a free port: the sketch pad's API answers with projections."""
    p = subprocess.Popen([str(APP), "serve", str(sample_path), "--port", "0"], stderr=subprocess.PIPE, text=True)
    try:
        for line in p.stderr:
            m = re.search(r"http://([\d.]+):(\d+)/", line)
            if m:
                break
        else:
            pytest.fail("serve did not say where it listens")
        yield f"http://{m.group(1)}:{m.group(2)}"
    finally:
        p.terminate()
        p.wait(10)


@pytest.mark.parametrize("sketch", SKETCHES, ids=lambda p: p.stem)
def test_projections_equal_the_sketch_pads(sample, server, sketch):
    body = json.loads(sketch.read_text())
    body["top"] = 5
    request = urllib.request.Request(server + "/api/query", json.dumps(body).encode(),
                                     {"Content-Type": "application/json"})
    with urllib.request.urlopen(request, timeout=60) as answer:
        expected = json.load(answer)
    result = sample.search(body, top=5)
    own = result.to_json(projections=True)
    for p, pose in enumerate(expected["poses"]):
        assert own["poses"][p]["sketch"] == pose["sketch"] and own["poses"][p]["strokes"] == pose["strokes"]
        for i, r in enumerate(pose["results"]):
            hit = result.poses[p][i]
            assert (hit.clip, hit.snapshot, hit.score) == (r["clip"], r["snapshot"], r["score"])
            for attribute, key in (("projection", "joints2d"), ("overlay", "overlay")):
                a = getattr(hit, attribute)
                assert a.shape == (21, 2) and a.dtype == np.float32
                # The JSON rounds to 1e-4 (app/result_json.cc round4).
                assert np.allclose(a, np.array(r[key]), atol=5.1e-5, rtol=0), (attribute, i)
                assert own["poses"][p]["results"][i][key] == r[key]
    for i, r in enumerate(expected.get("results", [])):
        for j, x in enumerate(r["poses"]):
            hit = result[i].poses[j]
            assert np.allclose(hit.projection, np.array(x["joints2d"]), atol=5.1e-5, rtol=0)
            assert np.allclose(hit.overlay, np.array(x["overlay"]), atol=5.1e-5, rtol=0)


def test_constants():
    assert len(s2m.JOINT_NAMES) == 21 and s2m.JOINT_NAMES[0] == "pelvis"
    assert s2m.PARENTS[0] == -1 and all(s2m.PARENTS[j] < j for j in range(1, 21))
    assert s2m.POSITION_STEP == 1 / 8192 and s2m.MAX_TOP == 1000
    assert run("--version").stdout.split() == ["sketch2mocap", s2m.__version__]
    assert (ROOT / "python" / "sketch2mocap" / "__init__.pyi").exists()

"""index, blend and evaluate against the commands they stand for."""

import json
import warnings

import numpy as np
import pytest

import sketch2mocap as s2m
from conftest import ROOT, SKETCHES, cli_json, run


def test_index_equals_the_commands(sample_path, tmp_path):
    calls = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the sample reads without rejections or notes
        db = s2m.index(ROOT / "data" / "sample", tmp_path / "py.s2m", progress=lambda *a: calls.append(a))
    assert isinstance(db, s2m.Database) and db.path == str(tmp_path / "py.s2m")
    assert calls and calls[-1][0] == calls[-1][1] == 8 and calls[-1][2] == db.frame_count
    cli = s2m.open(sample_path)
    assert np.array_equal(db.snapshot_steps, cli.snapshot_steps)
    assert np.array_equal(db.snapshot_frame, cli.snapshot_frame)
    assert [(c.name, c.frames, c.description) for c in db.clips] == [(c.name, c.frames, c.description)
                                                                      for c in cli.clips]
    # With the resampling flags as keywords.
    timed = s2m.index([ROOT / "data" / "sample"], tmp_path / "time.s2m", resample="time", snapshot_rate=10)
    run("index", ROOT / "data" / "sample", "-o", tmp_path / "time-cli.s2m", "--resample", "time",
        "--snapshot-rate", 10, "-q")
    assert np.array_equal(timed.snapshot_steps, s2m.open(tmp_path / "time-cli.s2m").snapshot_steps)
    assert timed.resample["method"] == "time" and timed.resample["snapshot_rate"] == 10


def test_index_errors_and_progress_exceptions(tmp_path):
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n")
    with pytest.raises(s2m.InputError, match="nothing could be indexed(.|\n)*broken.bvh"):
        s2m.index(bad, tmp_path / "bad.s2m")
    # Beside readable files, a rejected one is a warning (with strict=True, an error).
    with pytest.warns(s2m.RejectedFileWarning, match="broken.bvh"):
        db = s2m.index([ROOT / "data" / "sample", bad], tmp_path / "some.s2m")
    assert db.clip_count == 8
    with pytest.raises(s2m.InputError, match="strict: 1 files were rejected"):
        s2m.index([ROOT / "data" / "sample", bad], tmp_path / "strict.s2m", strict=True)
    assert not (tmp_path / "strict.s2m").exists()

    def fail(*_):
        raise RuntimeError("stop")

    with pytest.raises(RuntimeError, match="stop"):
        s2m.index(ROOT / "data" / "sample", tmp_path / "x.s2m", progress=fail)
    with pytest.raises(s2m.UsageError, match="resample"):
        s2m.index(ROOT / "data" / "sample", tmp_path / "x.s2m", resample="space")
    with pytest.raises(s2m.UsageError, match="snapshot_rate"):
        s2m.index(ROOT / "data" / "sample", tmp_path / "x.s2m", snapshot_rate=0)


def test_blend_equals_the_command(sample, sample_path, tmp_path):
    ranges = ["walk:0.5-2.0", "run:60f-240f@1.8", "jump"]
    motion = s2m.blend(sample, ranges, fps=24)
    motion.to_bvh(tmp_path / "py.bvh")
    args = [a for r in ranges for a in ("--clip", r)]
    run("blend", sample_path, *args, "--fps", 24, "-o", tmp_path / "cli.bvh")
    assert (tmp_path / "py.bvh").read_bytes() == (tmp_path / "cli.bvh").read_bytes()
    assert motion.bvh() == (tmp_path / "cli.bvh").read_text()
    n = motion.frame_count
    assert motion.positions.shape == (n, 21, 3) and motion.rotations.shape == (n, 21, 4)
    assert motion.root_positions.shape == (n, 3) and np.allclose(motion.positions[:, 0], motion.root_positions)
    assert motion.fps == 24 and [r["clip"] for r in motion.ranges] == ["walk", "run", "jump"]
    # The same ranges as dicts and tuples; a timeline dict.
    same = s2m.blend(sample, [{"clip": "walk", "start": 0.5, "end": 2.0}, {"clip": "run", "start": "60f",
                                                                          "end": "240f", "at": 1.8}, ("jump",)],
                     fps=24)
    assert np.array_equal(same.positions, motion.positions)
    timeline = s2m.blend(sample, motion.timeline())
    assert np.array_equal(timeline.positions, motion.positions)


def test_blend_from_a_search_equals_from_query(sample, sample_path, tmp_path):
    sketch = SKETCHES[[p.stem for p in SKETCHES].index("walk")]
    (tmp_path / "q.json").write_text(run("query", sample_path, sketch, "--top", 3, "--json").stdout)
    run("blend", sample_path, "--from-query", tmp_path / "q.json", "--top", 3, "-o", tmp_path / "cli.bvh",
        "--save-timeline", tmp_path / "cli-timeline.json")
    motion = s2m.blend(sample, sample.search(str(sketch), top=3), top=3)
    motion.to_bvh(tmp_path / "py.bvh")
    assert (tmp_path / "py.bvh").read_bytes() == (tmp_path / "cli.bvh").read_bytes()
    assert motion.timeline() == json.loads((tmp_path / "cli-timeline.json").read_text())
    assert motion.camera is not None


@pytest.mark.parametrize("flags,keywords", [
    (["--queries", 40, "--cost", "points"], dict(queries=40, cost="points")),
    (["--queries", 12, "--cost", "angle", "--input", "strokes", "--wobble", "0.01,0.03", "--seed", 7],
     dict(queries=12, cost="angle", input="strokes", wobble=[0.01, 0.03], seed=7)),
    (["--queries", 15, "--cost", "points", "--leave-out", "each", "--poses", "random,characteristic",
      "--subject-of", "^([a-z])"],
     dict(queries=15, cost="points", leave_out="each", poses=["random", "characteristic"], subject_of="^([a-z])")),
    (["--queries", 10, "--cost", "points", "--key-poses", 2, "--key-pose-gap", "0.3"],
     dict(queries=10, cost="points", key_poses=2, key_pose_gap=0.3)),
])
def test_evaluate_equals_eval(sample, sample_path, flags, keywords):
    expected = cli_json("eval", sample_path, "--json", *flags)
    got = s2m.evaluate(sample, **keywords)
    for j in (expected, got):
        j.pop("seconds")
    assert got == expected


def test_evaluate_refuses_what_eval_refuses(sample):
    with pytest.raises(s2m.UsageError, match="wobble"):
        s2m.evaluate(sample, queries=5, wobble=0.02)  # joints input
    with pytest.raises(s2m.UsageError, match="jitter"):
        s2m.evaluate(sample, queries=5, input="strokes", jitter=0.02)
    with pytest.raises(s2m.UsageError, match="queries"):
        s2m.evaluate(sample, queries=0)


def test_index_fbx_through_the_loaded_library(tmp_path):
    """FBX is read by libs2m_assimp.so, loaded on demand: from Python too, the same database as `index` writes."""
    fbx = ROOT.parent / "shared" / "rigs" / "mixamo-fbx" / "mixamo.fbx"
    if not fbx.exists():
        pytest.skip(f"{fbx} is absent: the FBX input test is skipped")
    db = s2m.index(fbx, tmp_path / "py.s2m")
    run("index", fbx, "-o", tmp_path / "cli.s2m", "-q")
    assert db.clip_count == 1 and (tmp_path / "py.s2m").read_bytes() == (tmp_path / "cli.s2m").read_bytes()

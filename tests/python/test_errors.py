"""Errors: the engine's InputError and UsageError as Python exceptions, with the program's file:line messages."""

import json

import numpy as np
import pytest

import sketch2mocap as s2m
from conftest import SKETCHES, run


def walk():
    return json.loads(SKETCHES[[p.stem for p in SKETCHES].index("walk")].read_text())


def test_bad_database_files(tmp_path):
    missing = tmp_path / "missing.s2m"
    with pytest.raises(s2m.InputError) as e:
        s2m.open(missing)
    assert e.value.file == str(missing) and str(e.value).startswith(f"{missing}: ")
    garbage = tmp_path / "garbage.s2m"
    garbage.write_bytes(b"not a database at all" * 100)
    with pytest.raises(s2m.InputError) as e:
        s2m.open(garbage)
    assert str(garbage) in str(e.value)
    # The program says the same.
    assert run("info", garbage, check=False).stderr.strip().endswith(str(e.value))


def test_truncated_database(sample_path, tmp_path):
    cut = tmp_path / "cut.s2m"
    cut.write_bytes(sample_path.read_bytes()[:5000])
    with pytest.raises(s2m.InputError) as e:
        s2m.open(cut, "all")
    assert e.value.file == str(cut)


def test_bad_queries(sample, tmp_path):
    with pytest.raises(s2m.InputError) as e:
        sample.search({"poses": []})
    assert str(e.value) == 'query: needs "poses": a non-empty array of key poses' and e.value.file == "query"
    bad = walk()
    bad["poses"][0]["strokes"][2]["points"] = [[1, 2]]
    with pytest.raises(s2m.InputError, match=r"^query: poses\[0\]\.strokes\[2\]: needs at least two points, has 1$"):
        sample.search(bad)
    # A file: its name and the line of a JSON syntax error, as `query` says them.
    broken = tmp_path / "broken.json"
    broken.write_text('{\n  "poses": [\n    {"joints": }\n  ]\n}\n')
    with pytest.raises(s2m.InputError) as e:
        sample.search(broken)
    assert e.value.file == str(broken) and "line 3, column 16" in e.value.message
    assert run("query", sample.path, broken, check=False).stderr.strip().endswith(str(e.value))
    with pytest.raises(s2m.InputError, match="cannot open the query file"):
        sample.search(tmp_path / "nowhere.json")
    with pytest.raises(s2m.InputError,
                       match=r"^joints: poses\[0\]: \"joints\" needs at least \"pelvis\" and \"collar\"$"):
        sample.search(joints={"head": (1, 2)})
    with pytest.raises(s2m.InputError, match="unknown joint"):
        sample.search(joints={"pelvis": (0, 0), "collar": (0, -1), "tail": (1, 1)})
    # In a batch, the query at fault is named, and nothing is searched.
    with pytest.raises(s2m.InputError, match=r"^queries\[1\]: needs \"poses\""):
        sample.search_many([walk(), {"poses": []}])


def test_usage_errors(sample):
    for keywords, name in ((dict(top=0), "top"), (dict(top=1001), "top"), (dict(vary_actions=99), "vary_actions"),
                           (dict(backend="gpu"), "backend"), (dict(cost="cheap"), "cost"),
                           (dict(pitch_range=(50, 10)), "pitch_range"), (dict(iterations=0), "iterations")):
        with pytest.raises(s2m.UsageError) as e:
            sample.search(walk(), **keywords)
        assert e.value.file == name, keywords
    with pytest.raises(s2m.UsageError):
        sample.search(walk(), joints=np.zeros((21, 2)))  # two sketches
    with pytest.raises(s2m.UsageError, match=r"\(21, 2\)"):
        sample.search(joints=np.zeros((20, 2)))
    with pytest.raises(s2m.UsageError, match="check"):
        s2m.open(sample.path, "everything")
    assert issubclass(s2m.UsageError, s2m.InputError) and issubclass(s2m.InputError, ValueError)


def test_unknown_clip(sample):
    with pytest.raises(s2m.InputError, match="no_such_clip"):
        sample.clip_poses("no_such_clip")
    with pytest.raises(s2m.InputError, match="clip 99"):
        sample.clip(99)
    with pytest.raises(s2m.InputError, match="no_such_clip"):
        s2m.blend(sample, ["no_such_clip"])
    with pytest.raises(s2m.UsageError):
        s2m.blend(sample, ["walk:2-1-0"])

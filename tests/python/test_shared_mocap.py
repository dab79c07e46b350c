"""On ../shared/mocap (skipped when it is absent): the arrays of a real corpus, and the same results as `query`."""

import numpy as np
import pytest

import sketch2mocap as s2m
from conftest import SKETCHES, cli_json
from test_search import check_result, strip_times


@pytest.fixture(params=["mocap", "mocap_every_frame"])
def database(request):
    """The corpus as `index` makes it by default (angle resampling), and with every frame a snapshot."""
    return request.getfixturevalue(request.param)


def test_every_frame_is_a_snapshot(mocap_every_frame):
    db = mocap_every_frame
    assert db.snapshot_count == db.frame_count and {c.fps for c in db.clips} == {120.0}
    for clip in db.clips:
        part = slice(clip.first_snapshot, clip.first_snapshot + clip.snapshot_count)
        assert np.array_equal(db.snapshot_frame[part], np.arange(clip.frames)), clip.name


def test_snapshot_positions_equal_the_decoded_positions(database):
    mocap = database
    pos = mocap.snapshot_positions
    n = mocap.snapshot_count
    assert pos.shape == (n, 20, 3) and pos.dtype == np.float32 and n > 10000
    # Every snapshot, against the engine's own decoding (SnapshotDb::pose).
    for s in range(n):
        pose = mocap.snapshot_pose(s)
        assert not pose[0].any() and np.array_equal(pose[1:], pos[s]), s
    assert np.array_equal(pos, mocap.snapshot_steps * np.float32(s2m.POSITION_STEP))


def test_every_frame_of_every_clip(database):
    """clip_poses of every clip: its frames, unit rotations, and its snapshots' frames posed as the snapshots."""
    mocap = database
    total = 0
    pos = mocap.snapshot_positions
    for clip in mocap.clips:
        positions, rotations = mocap.clip_poses(clip.name)
        assert positions.shape == (clip.frames, 21, 3) and rotations.shape == (clip.frames, 21, 4)
        assert np.isfinite(positions).all()
        assert np.allclose(np.linalg.norm(rotations, axis=2), 1, atol=1e-5)
        snaps = np.arange(clip.first_snapshot, clip.first_snapshot + clip.snapshot_count)
        frames = mocap.snapshot_frame[snaps]
        relative = positions[frames, 1:] - positions[frames, :1]
        assert np.allclose(relative, pos[snaps], atol=s2m.POSITION_STEP / 2 + 2e-5), clip.name
        total += clip.frames
    assert total == mocap.frame_count


@pytest.mark.parametrize("sketch", SKETCHES, ids=lambda p: p.stem)
def test_same_results_as_query(mocap, mocap_path, sketch):
    expected = cli_json("query", mocap_path, sketch, "--top", 10, "--json")
    result = mocap.search(str(sketch), top=10)
    check_result(result, expected)
    assert strip_times(result.to_json()) == strip_times(expected)

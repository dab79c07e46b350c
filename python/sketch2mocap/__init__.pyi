"""Type stubs of sketch2mocap (python/sketch2mocap/__init__.py and its compiled part _core)."""

import os
from typing import Any, Callable, Iterator, Literal, Mapping, Sequence, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str
JOINT_NAMES: tuple[str, ...]  # the 21 standard joints, "pelvis" first
PARENTS: tuple[int, ...]  # each joint's parent, -1 for the pelvis
POSITION_STEP: float  # metres of one stored step (1 / 8192)
MAX_TOP: int  # the most results a search returns (1000)

PathLike = Union[str, os.PathLike[str]]
Points = npt.ArrayLike  # (n, 2) canvas points, x right, y down
Backend = Literal["auto", "cpu", "vulkan", "reference"]
Cost = Literal["points", "angle"]

class InputError(ValueError):
    """Bad input; str() is "file:line: message" as the command line prints it."""

    file: str
    line: int
    message: str
    def __init__(self, what: str, file: str = "", line: int = 0, message: str | None = None) -> None: ...

class UsageError(InputError):
    """A keyword out of its range, or keywords that cannot go together."""

class RejectedFileWarning(UserWarning): ...
class IndexNote(UserWarning): ...

class Clip:
    index: int
    name: str
    description: str
    action: str | None
    source: str
    fps: float
    frames: int
    duration: float
    first_snapshot: int
    snapshot_count: int

class Hit:
    """A snapshot a key pose matched (a result of `query --json`; degrees)."""

    rank: int
    clip: str
    clip_index: int
    description: str
    action: str | None
    pose: int
    snapshot: int
    frame: int
    time: float
    score: float
    time_weight: float | None
    consensus: float | None
    error_estimate: float | None
    promoted: bool | None
    yaw: float
    pitch: float
    arms_swapped: bool
    legs_swapped: bool
    database: int
    @property
    def projection(self) -> npt.NDArray[np.float32]: ...  # (21, 2) screen metres, y up
    @property
    def overlay(self) -> npt.NDArray[np.float32]: ...  # (21, 2) canvas units, y down

class ClipResult:
    """A clip of a combined ranking (several key poses or curves)."""

    rank: int
    clip: str
    clip_index: int
    description: str
    action: str | None
    database: int
    score: float
    pose_score: float
    curve_score: float | None
    poses: list[Hit]
    curves: list[dict[str, Any]]

class SearchResult(Sequence[Union[Hit, ClipResult]]):
    combined: bool
    poses: list[list[Hit]]
    clips: list[ClipResult]
    backend: str
    milliseconds: float
    clips_searched: int
    def __len__(self) -> int: ...
    @overload
    def __getitem__(self, i: int) -> Hit | ClipResult: ...
    @overload
    def __getitem__(self, i: slice) -> list[Hit | ClipResult]: ...
    def __iter__(self) -> Iterator[Hit | ClipResult]: ...
    def to_json(self, projections: bool = False) -> dict[str, Any]: ...

class Database:
    path: str
    generator: str
    resample: dict[str, Any]
    clip_count: int
    frame_count: int
    snapshot_count: int
    sections: dict[str, int]
    clips: list[Clip]
    def __len__(self) -> int: ...
    def clip(self, clip: str | int | Clip) -> Clip: ...
    @property
    def snapshot_positions(self) -> npt.NDArray[np.float32]: ...  # (N, 20, 3) metres, a copy
    @property
    def snapshot_steps(self) -> npt.NDArray[np.int16]: ...  # (N, 20, 3) a read-only view of the file
    @property
    def snapshot_clip(self) -> npt.NDArray[np.int32]: ...  # (N,) read-only view
    @property
    def snapshot_frame(self) -> npt.NDArray[np.int32]: ...  # (N,) read-only view
    @property
    def snapshot_time(self) -> npt.NDArray[np.float32]: ...  # (N,) read-only view
    def snapshot_pose(self, snapshot: int) -> npt.NDArray[np.float32]: ...  # (21, 3)
    def clip_poses(self, clip: str | int | Clip) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...
    def search(
        self,
        query: Mapping[str, Any] | PathLike | None = None,
        *,
        joints: npt.ArrayLike | Mapping[str, Sequence[float]] | Sequence[Mapping[str, Sequence[float]]] | None = None,
        strokes: Sequence[Points | Mapping[str, Any]] | Mapping[str, Points] | None = None,
        width: float | None = None,
        height: float | None = None,
        top: int = 10,
        all_snapshots: bool = False,
        text: str | None = None,
        vary_actions: int = 0,
        time_sigma: float = 0.5,
        curve_weight: float = 0.01,
        curve_window: float = 1.0,
        backend: Backend = "auto",
        cost: Cost = "points",
        iterations: int = 5,
        shrink: float = 3.0,
        pitch_range: tuple[float, float] = (-10.0, 55.0),
        consensus: int = 16,
        consensus_margin: float = 0.0015,
        diversity: float = 0.02,
        calibration: PathLike | None = None,
        ann: bool = False,
        ann_index: PathLike | None = None,
        ann_neighbours: int = 1000,
        ann_checks: int = 4000,
    ) -> SearchResult: ...
    def search_many(
        self,
        queries: Sequence[Mapping[str, Any] | PathLike | npt.ArrayLike],
        *,
        top: int = 10,
        all_snapshots: bool = False,
        text: str | None = None,
        vary_actions: int = 0,
        time_sigma: float = 0.5,
        curve_weight: float = 0.01,
        curve_window: float = 1.0,
        backend: Backend = "auto",
        cost: Cost = "points",
        iterations: int = 5,
        shrink: float = 3.0,
        pitch_range: tuple[float, float] = (-10.0, 55.0),
        consensus: int = 16,
        consensus_margin: float = 0.0015,
        diversity: float = 0.02,
        calibration: PathLike | None = None,
        ann: bool = False,
        ann_index: PathLike | None = None,
        ann_neighbours: int = 1000,
        ann_checks: int = 4000,
    ) -> list[SearchResult]: ...

class Motion:
    fps: float
    frame_count: int
    duration: float
    skeleton_clip: str
    ranges: list[dict[str, Any]]
    seams: list[dict[str, Any]]
    camera: tuple[float, float] | None
    @property
    def positions(self) -> npt.NDArray[np.float32]: ...  # (frames, 21, 3)
    @property
    def rotations(self) -> npt.NDArray[np.float32]: ...  # (frames, 21, 4) x, y, z, w
    @property
    def root_positions(self) -> npt.NDArray[np.float32]: ...  # (frames, 3)
    @property
    def rest_offsets(self) -> npt.NDArray[np.float32]: ...  # (21, 3)
    def timeline(self) -> dict[str, Any]: ...
    def bvh(self) -> str: ...
    def to_bvh(self, path: PathLike) -> None: ...

def open(path: PathLike, check: Literal["index", "snapshots", "all"] = "snapshots") -> Database: ...
def index(
    paths: PathLike | Sequence[PathLike],
    out: PathLike,
    *,
    resample: Literal["angle", "time"] = "angle",
    snapshot_rate: float = 30.0,
    angle_threshold: float = 30.0,
    time_threshold: float = 0.5,
    fps: float = 120.0,
    map: PathLike | None = None,
    units: Literal["auto", "m", "dm", "cm", "mm", "inch", "cmu"] = "auto",
    skeleton: PathLike | None = None,
    descriptions: PathLike | None = None,
    jobs: int = 0,
    strict: bool = False,
    progress: Callable[[int, int, int], object] | None = None,
    ann: bool = False,
    ann_algorithm: Literal["kdtree", "kmeans"] = "kdtree",
    ann_yaws: int = 8,
    ann_pitches: int = 2,
    ann_run: float = 0.03,
    ann_max_run: int = 16,
    ann_trees: int = 4,
    ann_branching: int = 32,
) -> Database: ...
def blend(
    db: Database | PathLike,
    ranges: SearchResult | Mapping[str, Any] | str | tuple[Any, ...] | Sequence[str | Mapping[str, Any] | tuple[Any, ...]],
    *,
    fps: float | None = None,
    transition: float | None = None,
    skeleton: str | None = None,
    bind_pose: Literal["rest", "mean"] | None = None,
    top: int = 3,
    window: float = 1.0,
) -> Motion: ...
def evaluate(
    db: Database | PathLike,
    *,
    queries: int = 1000,
    cost: Literal["points", "angle", "both"] = "both",
    seed: int = 1,
    leave_out: str | Sequence[str] | None = None,
    subject_of: str | None = None,
    poses: str | Sequence[str] = "random",
    input: Literal["joints", "strokes", "image"] = "joints",
    jitter: float | Sequence[float] | None = None,
    extremity_jitter: float | None = None,
    distort: float | None = None,
    wobble: float | Sequence[float] | None = None,
    end_error: float | None = None,
    foreshortening: float | None = None,
    head_circle: float | None = None,
    inward: float | None = None,
    limbs_from_trunk: bool = False,
    drop: str | Sequence[str] | None = None,
    unnamed: bool = False,
    ground: bool = False,
    ground_weight: float | None = None,
    with_curve: str | None = None,
    curve_duration: float | None = None,
    curve_weight: float | None = None,
    curve_window: float | None = None,
    vary_actions: int = 0,
    key_poses: Literal[1, 2] = 1,
    key_pose_gap: float | None = None,
    hub_weight: float | None = None,
    hub_references: int | None = None,
    calibrate: bool = False,
    trace: PathLike | None = None,
    dump: PathLike | None = None,
    backend: Backend = "auto",
    iterations: int = 5,
    shrink: float = 3.0,
    pitch_range: tuple[float, float] = (-10.0, 55.0),
    consensus: int = 16,
    consensus_margin: float = 0.0015,
    diversity: float = 0.02,
    ann: bool = False,
    ann_index: PathLike | None = None,
    ann_neighbours: int = 1000,
    ann_checks: int = 4000,
) -> dict[str, Any]: ...

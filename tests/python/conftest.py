"""Fixtures of the Python module's tests: the built program, databases it indexed, and its answers.

CTest (tests/CMakeLists.txt, s2m_python) runs these with PYTHONPATH at the build's python/
folder and S2M_APP naming the program; by hand:
    PYTHONPATH=build/python S2M_APP=build/app/sketch2mocap python3 -m pytest -q tests/python
"""

import json
import os
import pathlib
import subprocess

import pytest

import sketch2mocap as s2m

ROOT = pathlib.Path(__file__).resolve().parents[2]
SKETCHES = sorted((ROOT / "data" / "sketches").glob("*.json"))
SHARED_MOCAP = pathlib.Path(os.environ.get("S2M_SHARED_MOCAP", ROOT.parent / "shared" / "mocap"))


def _app():
    if os.environ.get("S2M_APP"):
        return pathlib.Path(os.environ["S2M_APP"])
    # The module's build folder is <build>/python/sketch2mocap: the program is <build>/app/sketch2mocap.
    return pathlib.Path(s2m._core.__file__).resolve().parents[2] / "app" / "sketch2mocap"


APP = _app()


def run(*args, check=True):
    """The program's output (stdout) for these arguments."""
    p = subprocess.run([str(APP), *map(str, args)], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"sketch2mocap {' '.join(map(str, args))} exited {p.returncode}: {p.stderr}")
    return p


def cli_json(*args):
    return json.loads(run(*args).stdout)


@pytest.fixture(scope="session")
def app():
    assert APP.exists(), f"{APP} is not built (build the sketch2mocap target, or set S2M_APP)"
    return APP


@pytest.fixture(scope="session")
def sample_path(app, tmp_path_factory):
    """data/sample indexed by the program, as the README's first session does."""
    path = tmp_path_factory.mktemp("sample") / "sample.s2m"
    run("index", ROOT / "data" / "sample", "-o", path, "-q")
    return path


@pytest.fixture(scope="session")
def sample(sample_path):
    return s2m.open(sample_path)


@pytest.fixture(scope="session")
def mocap_path(app, tmp_path_factory):
    """../shared/mocap indexed by the program (skipped when the corpus is absent)."""
    if not SHARED_MOCAP.is_dir():
        pytest.skip(f"{SHARED_MOCAP} is absent: the tests on the shared CMU corpus are skipped")
    path = tmp_path_factory.mktemp("mocap") / "mocap.s2m"
    run("index", SHARED_MOCAP, "-o", path, "-q")
    return path


@pytest.fixture(scope="session")
def mocap(mocap_path):
    return s2m.open(mocap_path, "all")


@pytest.fixture(scope="session")
def mocap_every_frame(mocap_path):
    """../shared/mocap indexed with every frame a snapshot (--resample time --snapshot-rate 120)."""
    path = mocap_path.with_name("mocap-every-frame.s2m")
    run("index", SHARED_MOCAP, "-o", path, "-q", "--resample", "time", "--snapshot-rate", 120)
    return s2m.open(path, "all")

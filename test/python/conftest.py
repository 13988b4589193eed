"""Fixtures of the Python tests: the C++ tools CMake passes in (HFSD_LABEL_DUMP, HFSD_SEGMENT_PCD,
HFSD_SIM), simulated scans they make, and the dev data in ../shared/data (tests that need it
skip with the reason when it is absent)."""

import os
import pathlib
import subprocess

import pytest

SOURCE_DIR = pathlib.Path(os.environ.get("HFSD_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
DATA_DIR = SOURCE_DIR.parent / "shared" / "data"
KITTI_SCAN = DATA_DIR / "semantickitti" / "sequences" / "00" / "velodyne" / "000000.bin"
OUSTER_SCAN = DATA_DIR / "ouster" / "os1-32_1024.pcd"
OUSTER_128 = DATA_DIR / "ouster" / "os0-128_1024_outdoor.pcd"
SIM_HEIGHT = 1.8  # hfsd_sim's default mount height (sensor_to_base is a pure translation)


def tool(name):
    """The path of a C++ tool from the environment CMake sets; skips when run without it."""
    path = os.environ.get(name)
    if not path or not os.path.exists(path):
        pytest.skip(f"{name} is not set to a built tool (run through CMake: make run_tests / ctest)")
    return path


def data_file(path):
    if not path.exists():
        pytest.skip(f"dev data {path} is absent (../shared/data is not part of a clone)")
    return path


def run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=300, **kw)


@pytest.fixture(scope="session")
def sim_dir(tmp_path_factory):
    """A simulated yard: an unorganized HDL-64 scan (.bin) and an organized OS0-128 scan (.pcd)."""
    sim = tool("HFSD_SIM")
    out = tmp_path_factory.mktemp("sim")
    for sensor, fmt in (("hdl64", "kitti"), ("os0-128", "pcd")):
        r = run([sim, "--scene", "yard", "--sensor", sensor, "--format", fmt, "--out", out / fmt])
        assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="session")
def sim_bin(sim_dir):
    return sim_dir / "kitti" / "sequences" / "00" / "velodyne" / "000000.bin"


@pytest.fixture(scope="session")
def sim_pcd(sim_dir):
    return sim_dir / "pcd" / "000000.pcd"

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
CMU = SHARED / "mocap" / "cmu"
ASF = CMU / "35.asf"
AMC = CMU / "35_01.amc"
BVH = CMU / "02_01.bvh"
NEEDED = [ASF, AMC, BVH, SHARED / "mocap" / "more" / "16_15.amc",
          SHARED / "robots" / "robotis_op3" / "scene.xml"]


def pytest_configure(config):
    """The tests run on real captures and a real robot: without them, one line
    saying which data they need and where, instead of many unrelated failures."""
    missing = [p for p in NEEDED if not p.is_file()]
    if missing:
        pytest.exit(f"the tests read real data from {SHARED} (mocap/cmu: 35.asf, 35_01.amc, "
                    f"02_01.bvh; mocap/more; robots/robotis_op3), missing: "
                    f"{', '.join(str(p.relative_to(SHARED.parent)) for p in missing)}",
                    returncode=2)


def _raw():
    from gaitevo.reference import ReferenceOptions
    return ReferenceOptions(symmetric=False, amplitude="1")

os.environ.setdefault("MUJOCO_GL", "egl")
# Many tests (and the CLI processes they start) compile the same MJX programs:
# one persistent XLA cache for the session, removed at exit. Set before JAX loads.
if "JAX_COMPILATION_CACHE_DIR" not in os.environ:
    _cache = tempfile.mkdtemp(prefix="gaitevo-xla-cache-")
    os.environ["JAX_COMPILATION_CACHE_DIR"] = _cache
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)


@pytest.fixture(scope="session")
def robot():
    from gaitevo.robot import load_robot
    return load_robot("qrio")


@pytest.fixture(scope="session")
def ref35(robot):
    """35_01 retargeted as captured: not mirror-averaged, full amplitude."""
    from gaitevo.reference import build_reference
    return build_reference([ASF, AMC], robot, _raw())


@pytest.fixture(scope="session")
def kin35():
    from gaitevo.mocap import load_kinematics
    return load_kinematics(ASF, AMC)

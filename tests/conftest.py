import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CMU = ROOT.parent / "shared" / "mocap" / "cmu"
ASF = CMU / "35.asf"
AMC = CMU / "35_01.amc"
BVH = CMU / "02_01.bvh"

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.fixture(scope="session")
def robot():
    from gaitevo.robot import load_robot
    return load_robot("qrio")


@pytest.fixture(scope="session")
def ref35(robot):
    from gaitevo.reference import build_reference
    return build_reference([ASF, AMC], robot)


@pytest.fixture(scope="session")
def kin35():
    from gaitevo.mocap import load_kinematics
    return load_kinematics(ASF, AMC)

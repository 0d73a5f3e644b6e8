"""Readers and forward kinematics on the real CMU files."""

import numpy as np
import pytest
from conftest import AMC, ASF, BVH

from gaitevo.mocap import amc_kinematics, load_kinematics, read_amc, read_asf, read_bvh
from gaitevo.mocap.rotations import euler_matrix
from gaitevo.reference.build import _drop_tpose
from gaitevo.reference.gait import foot_contacts, heel_strikes


def test_asf_units_and_bones():
    sk = read_asf(ASF)
    assert sk.length_unit_m == pytest.approx(0.0254 / 0.45)
    assert len(sk.bones) == 30
    femur = sk.bones["lfemur"]
    assert femur.dofs == ("rx", "ry", "rz")
    assert femur.axis_rad == pytest.approx(np.deg2rad([0, 0, 20]))
    assert femur.length_m == pytest.approx(7.41015 * 0.0254 / 0.45)
    assert femur.limits_rad[0] == pytest.approx(np.deg2rad([-160, 20]))
    assert sk.bones["ltibia"].parent == "lfemur"
    assert sk.root_order == ("tx", "ty", "tz", "rx", "ry", "rz")


def test_amc_frames_and_channel_order():
    sk = read_asf(ASF)
    m = read_amc(AMC, sk)
    assert m.n_frames == 358
    # First frame, as written in the file (degrees -> radians, ASF units -> m).
    assert m.channels["lfoot"][0] == pytest.approx(np.deg2rad([-6.36063, 8.24507]))
    assert m.root[0, :3] == pytest.approx(np.array([4.40047, 17.8934, -21.0986]) * 0.0254 / 0.45)


def test_fk_preserves_bone_lengths(kin35):
    sk = read_asf(ASF)
    for name, b in sk.bones.items():
        i = kin35.names.index(name)
        L = np.linalg.norm(kin35.end[:, i] - kin35.start[:, i], axis=-1)
        assert L == pytest.approx(np.full(len(L), b.length_m), abs=1e-9)


def test_axis_frame_composition():
    """A bone's rx rotates about its axis frame's x axis: L = C Rx C^-1."""
    sk = read_asf(ASF)
    m = read_amc(AMC, sk)
    theta = 0.7
    ch = {k: np.zeros((1, v.shape[1])) for k, v in m.channels.items()}
    ch["ltibia"] = np.array([[theta]])
    import dataclasses
    zero = dataclasses.replace(m, root=np.zeros((1, 6)), channels=ch)
    kin = amc_kinematics(zero)
    i = kin.names.index("ltibia")
    C = euler_matrix(np.deg2rad([0, 0, 20]), "XYZ")
    axis_cmu = C[:, 0]  # the knee axis, tilted 20 degrees about z
    from gaitevo.mocap.kinematics import P_CMU_TO_ROBOT as P
    R = P.T @ kin.rot[0, i] @ P  # back to CMU axes
    # R is a rotation by theta about axis_cmu.
    assert R @ axis_cmu == pytest.approx(axis_cmu, abs=1e-12)
    assert np.arccos((np.trace(R) - 1) / 2) == pytest.approx(theta, abs=1e-12)


def _gait_checks(kin, travel_range):
    root = kin.root_position()
    travel = np.linalg.norm((root[-1] - root[0])[:2])
    assert travel_range[0] < travel < travel_range[1]
    # Z is up: the pelvis stays about a leg length above the feet.
    feet_z = kin.foot_points()[..., 2].min()
    assert 0.7 < np.median(root[:, 2]) - feet_z < 1.2
    c = foot_contacts(kin)
    hs = sorted([(t, "L") for t in heel_strikes(c[:, 0])] + [(t, "R") for t in heel_strikes(c[:, 1])])
    sides = [s for _, s in hs]
    assert len(sides) >= 3
    assert all(a != b for a, b in zip(sides, sides[1:])), f"feet do not alternate: {hs}"
    left = [t for t, s in hs if s == "L"]
    stride_s = np.diff(left) / kin.frame_rate_hz
    assert np.all((0.8 < stride_s) & (stride_s < 1.5))
    # Always at least one foot down (walking, not running).
    assert np.mean(c.any(axis=1)) > 0.95


def test_cmu_35_01_geometry(kin35):
    assert kin35.leg_length_m() == pytest.approx(0.87, abs=0.05)
    _gait_checks(kin35, (3.6, 4.0))


def test_bvh_02_01_same_kind_of_motion():
    mot = read_bvh(BVH)
    assert mot.n_frames == 344 and mot.values.shape[1] == 96
    assert mot.frame_rate_hz == pytest.approx(120, rel=1e-3)
    kin = load_kinematics(BVH)
    kin2, dropped = _drop_tpose(kin)
    assert dropped == 1  # frame 0 is a T-pose
    _gait_checks(kin2, (3.0, 3.8))

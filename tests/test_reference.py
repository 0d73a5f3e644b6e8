"""Retargeting, gait cycle, looped arrays and the .npz format."""

import numpy as np
import pytest
from conftest import AMC, ASF, BVH, ROOT

from gaitevo.reference import ReferenceOptions, build_reference, load_reference, save_reference
from gaitevo.reference.normative import normative_reference


def test_stride_found_for_35_01(ref35):
    m = ref35.meta
    assert 1.0 < m["stride_s_human"] < 1.25
    assert 1.2 < m["stride_length_m_human"] < 1.7
    # Froude scaling: robot stride = human stride * sqrt(L_robot / L_human).
    s = np.sqrt(m["leg_length_m_robot"] / m["leg_length_m_human"])
    assert m["stride_s"] == pytest.approx(m["stride_s_human"] * s)
    assert m["source_sha256"]["35.asf"].startswith("2a8e2eda")


def test_targets_inside_limits_and_clipping_reported(robot, ref35):
    q = ref35.arrays.q
    assert np.all(q >= robot.joint_lower) and np.all(q <= robot.joint_upper)
    assert set(ref35.meta["clipped_fraction"]) == set(robot.joint_names)
    # A robot with narrow knees clips, and says how much.
    import dataclasses
    narrow = dataclasses.replace(robot, joint_upper=robot.joint_upper.copy())
    k = robot.joint_names.index("l_knee")
    narrow.joint_upper[k] = 0.6
    ref = build_reference([ASF, AMC], narrow, ReferenceOptions(amplitude="1"))
    assert 0.05 < ref.meta["clipped_fraction"]["l_knee"] < 0.9
    assert ref.arrays.q[:, k].max() <= 0.6


def test_human_like_joint_ranges(ref35, robot):
    q = np.degrees(ref35.arrays.q[100:])
    j = {n: i for i, n in enumerate(robot.joint_names)}
    for side in "lr":
        knee = q[:, j[f"{side}_knee"]]
        assert 50 < knee.max() < 85 and knee.min() < 25
        hip = q[:, j[f"{side}_hip_pitch"]]
        assert 30 < hip.max() - hip.min() < 55


def test_loop_is_periodic_and_fixed_length(ref35):
    a = ref35.arrays
    T = a.q.shape[0]
    assert T == 1000 and int(a.length) == T and a.mask.sum() == T
    assert np.all((a.phase >= 0) & (a.phase < 1))
    stride_steps = ref35.meta["stride_s"] / float(a.dt)
    t = np.arange(200, 600)
    later = t + stride_steps
    lo = np.floor(later).astype(int)
    w = (later - lo)[:, None]
    shifted = a.q[lo] * (1 - w) + a.q[lo + 1] * w
    assert np.max(np.abs(shifted - a.q[t])) < np.deg2rad(4)
    # Velocities are the derivative of the targets.
    assert np.allclose(a.dq[1:-1], (a.q[2:] - a.q[:-2]) / (2 * a.dt), atol=1e-3)
    # Both feet alternate in the expected schedule, and it moves forward.
    assert a.contact[:, 0].mean() > 0.4 and a.contact[:, 1].mean() > 0.4
    assert 0.3 < a.root_vel[200:, 0].mean() < 1.0


def test_speed_option_slows_the_gait(robot):
    slow = build_reference([ASF, AMC], robot, ReferenceOptions(speed=0.5, duration_s=5))
    fast = build_reference([ASF, AMC], robot, ReferenceOptions(duration_s=5))
    assert slow.meta["stride_s"] == pytest.approx(2 * fast.meta["stride_s"])
    assert slow.arrays.q.shape == (250, 22)


def test_bvh_reference(robot):
    ref = build_reference([BVH], robot)
    assert 1.0 < ref.meta["stride_s_human"] < 1.25
    assert ref.meta["dropped_leading_frames"] == 1


def test_npz_round_trip(tmp_path, ref35):
    p = save_reference(tmp_path / "r.npz", ref35)
    back = load_reference(p)
    for a, b in zip(ref35.arrays, back.arrays):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert back.meta["stride_s_human"] == ref35.meta["stride_s_human"]
    j = back.as_jax()
    assert j.q.shape == (1000, 22) and str(j.q.dtype) == "float32"


def test_builtin_default_matches_committed(robot):
    committed = load_reference(ROOT / "mocap_data" / "normative_qrio.npz")
    fresh = normative_reference(robot)
    np.testing.assert_allclose(committed.arrays.q, fresh.arrays.q, atol=1e-6)
    assert committed.meta["source"] == ["builtin:normative"]


def _sole_tilt_in_stance(ref, robot):
    """Largest tilt (rad) of each robot sole over the frames the reference
    says that foot is on the floor, after the ramp-in, pelvis held level."""
    import mujoco
    from gaitevo.robot import load_model
    model = load_model(robot)
    data = mujoco.MjData(model)
    adr = [model.jnt_qposadr[model.joint(n).id] for n in robot.joint_names]
    feet = [model.body(f"{s}_foot").id for s in "lr"]
    A = ref.arrays
    tilt = [[], []]
    for t in range(100, 160):
        data.qpos[:] = 0
        data.qpos[3] = 1
        data.qpos[adr] = A.q[t]
        mujoco.mj_kinematics(model, data)
        for k in range(2):
            if A.contact[t, k] > 0.5:
                tilt[k].append(np.arccos(np.clip(data.xmat[feet[k]].reshape(3, 3)[2, 2], -1, 1)))
    return np.array([np.percentile(x, 30) for x in tilt]), np.array([np.max(x) for x in tilt])


def test_soles_flat_in_stance(robot, ref35):
    """The ankles put the robot's soles where the human's are: flat on the
    floor through mid-stance (heel strike and toe-off tilt them, as in the
    capture), always level with sole_tilt=0 (the default)."""
    human = build_reference([ASF, AMC], robot, ReferenceOptions(sole_tilt=1.0, symmetric=False,
                                                                amplitude="1"))
    low, worst = _sole_tilt_in_stance(human, robot)
    assert np.all(low < 0.04) and np.all(worst > 0.3), (low, worst)
    _, worst0 = _sole_tilt_in_stance(ref35, robot)  # the default: sole_tilt=0
    assert np.all(worst0 < 0.08), worst0


def test_symmetric_option_mirrors_the_stride(robot):
    from gaitevo.reference.build import mirror_map
    ref = build_reference([ASF, AMC], robot, ReferenceOptions(symmetric=True, ramp_in_s=0.0,
                                                              amplitude="1"))
    raw = build_reference([ASF, AMC], robot, ReferenceOptions(ramp_in_s=0.0, symmetric=False,
                                                              amplitude="1"))
    partner, sign = mirror_map(robot)
    j = {n: i for i, n in enumerate(robot.joint_names)}
    assert partner[j["l_hip_roll"]] == j["r_hip_roll"] and sign[j["l_hip_roll"]] == -1
    assert sign[j["l_knee"]] == 1 and partner[j["waist_yaw"]] == j["waist_yaw"]
    # Right leg = mirrored left leg half a stride later (to the loop's sampling).
    stride = ref.meta["stride_s"]
    half = int(round(stride / 2 / ref.control_dt))
    t = np.arange(100, 300)
    dt_err = abs(half * ref.control_dt - stride / 2) / stride  # fraction of a cycle off
    q = ref.arrays.q
    for n in ("hip_roll", "hip_pitch", "knee", "ankle_pitch", "hip_yaw"):
        l, r = j[f"l_{n}"], j[f"r_{n}"]
        dq = np.abs(np.gradient(q[:, l])).max()
        assert np.abs(q[t, r] - sign[l] * q[t + half, l]).max() < 0.01 + dq * dt_err * 80
    # The capture itself is not symmetric (its right leg is more adducted).
    roll = raw.arrays.q[100:, [j["l_hip_roll"], j["r_hip_roll"]]].mean(0)
    roll_s = q[100:, [j["l_hip_roll"], j["r_hip_roll"]]].mean(0)
    assert abs(roll[0] + roll[1]) > 0.05
    assert abs(roll_s[0] + roll_s[1]) < 0.01

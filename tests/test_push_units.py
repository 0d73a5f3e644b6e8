"""Pushes fair across robots: ``push_dv_mps`` is the velocity change a push's impulse
gives the robot's whole mass, the same on the 7.3 kg QRIO, the 3.15 kg OP3 and the
33 kg G1, measured on each robot's own model."""

import dataclasses

import mujoco
import numpy as np
import pytest
from conftest import SHARED

from gaitevo.errors import GaitevoError
from gaitevo.reference.normative import normative_reference
from gaitevo.robot import load_robot
from gaitevo.rollout import EpisodeConfig, PerturbConfig, make_problem
from gaitevo.rollout import perturb as P
from gaitevo.rollout.problem import robot_mass
from gaitevo.schema import validate

ROBOTS = {"qrio": "qrio", "op3": str(SHARED / "robots" / "robotis_op3" / "scene.xml"),
          "g1": str(SHARED / "robots" / "unitree_g1" / "scene.xml")}
DV = 0.3  # m/s


def _com_kick(pb, push: bool, gravity: bool) -> float:
    """Forward velocity change of the robot's centre of mass over the first push of
    the problem's first world, which starts at 0.3 s, from the reference's first
    pose held; the push is the one the episodes apply (the world's draw, on the
    torso, :func:`perturb.push_force`)."""
    m = pb.model.__copy__()
    if not gravity:  # a robot in free fall: nothing but the push moves its mass
        m.opt.gravity[:] = 0
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    keys = P.jax.random.split(P.jax.random.key(0), 1)
    dr = P.draws(keys, pb.episode.perturb, pb.draw_sizes)
    t0, f = np.asarray(dr.push_t0)[0], np.asarray(dr.push_f)[0]
    d = mujoco.MjData(m)
    d.qpos[:] = pb.qpos0
    d.ctrl[:] = pb.reference.arrays.q[0]
    root, torso = m.body(pb.spec.root_body).id, pb.layout.torso_body
    v = []
    steps = int(round((t0[0] + pb.episode.perturb.push_s) / m.opt.timestep))
    start = int(round(t0[0] / m.opt.timestep))
    for i in range(steps + 1):
        if i == start:
            mujoco.mj_forward(m, d)
            mujoco.mj_subtreeVel(m, d)
            v.append(d.subtree_linvel[root, :2].copy())
        if i == steps:
            break
        d.xfrc_applied[torso, :2] = P.push_force(np, i * m.opt.timestep, t0, f,
                                                 pb.episode.perturb.push_s) if push else 0
        mujoco.mj_step(m, d)
    mujoco.mj_forward(m, d)
    mujoco.mj_subtreeVel(m, d)
    return d.subtree_linvel[root, :2] - v[0], f[0]


def _problem(name):
    spec = load_robot(ROBOTS[name])
    cfg = PerturbConfig(push_dv_mps=(DV, DV), push_s=0.1, push_every_s=0.3)
    return make_problem(spec, normative_reference(spec), EpisodeConfig(duration_s=0.6,
                        perturb=cfg), backend="native")


@pytest.mark.parametrize("name", ROBOTS)
def test_a_push_of_dv_gives_every_robot_that_velocity_change(name):
    """In free fall the push of ``DV`` m/s changes the robot's centre-of-mass velocity
    by ``DV`` (its force is ``M DV / T`` for the robot's own mass ``M``); standing on
    the floor, the feet's friction takes some of it, and the kick is still most of
    ``DV`` and never more."""
    pb = _problem(name)
    mass = robot_mass(pb.model)
    force = pb.episode.perturb.push_n
    assert force == pytest.approx((mass * DV / 0.1,) * 2, rel=1e-12)
    free, f = _com_kick(pb, push=True, gravity=False)
    assert np.linalg.norm(f) == pytest.approx(mass * DV / 0.1, rel=1e-5)
    np.testing.assert_allclose(free, DV * f / np.linalg.norm(f), atol=0.01 * DV)
    kick = _com_kick(pb, True, True)[0] - _com_kick(pb, False, True)[0]
    along = float(kick @ f / np.linalg.norm(f))
    assert 0.4 * DV < along < 1.1 * DV, (name, kick)


def test_a_push_is_newtons_or_a_velocity_change_not_both():
    with pytest.raises(GaitevoError, match="push_dv_mps"):
        validate(PerturbConfig(push_n=(0, 10), push_dv_mps=(0, 0.1)))
    with pytest.raises(GaitevoError, match="push_dv_mps"):
        validate(PerturbConfig(push_dv_mps=(0.2, 0.1)))
    with pytest.raises(ValueError, match="in_newtons"):  # never drawn unconverted
        P.draw(P.jax.random.key(0), PerturbConfig(push_dv_mps=(0, 0.1)), 2, 2, 2, 1.0)
    qrio = PerturbConfig(push_dv_mps=(0.0, 1.0 / 7.3)).in_newtons(7.3)
    assert qrio.push_n == pytest.approx((0.0, 10.0), abs=1e-12)
    assert qrio.push_dv_mps == (0.0, 0.0) and np.float32(qrio.push_n[1]) == np.float32(10.0)
    same = PerturbConfig(push_n=(0, 10))
    assert same.in_newtons(3.0) is same
    assert dataclasses.replace(same).pushes and PerturbConfig(push_dv_mps=(0, 0.1)).pushes

"""The OP3 and the Unitree G1 (../shared/robots): each loads by its built-in joint map,
builds references, and its episodes agree between MJX and native MuJoCo, pushes
included, within the agreement tolerance of tests/test_rollout.py."""

import dataclasses

import jax
import numpy as np
import pytest
from conftest import AMC, ASF, NEEDS_WARP, OLD_WORLD, SHARED

from gaitevo.errors import ConfigError
from gaitevo.policy import PolicyConfig, init_params
from gaitevo.reference import ReferenceOptions, build_reference
from gaitevo.reference.normative import normative_reference
from gaitevo.robot import PhysicsConfig, load_model, load_robot
from gaitevo.rollout import EpisodeConfig, FallConfig, PerturbConfig, make_evaluator, make_problem

pytestmark = pytest.mark.timeout(900)

MODELS = {"op3": SHARED / "robots" / "robotis_op3" / "scene.xml",
          "g1": SHARED / "robots" / "unitree_g1" / "scene.xml"}
AGREEING = PhysicsConfig(solver="cg", iterations=20, ls_iterations=10)


def test_the_g1_loads_with_its_settings():
    """The G1's robot YAML: 29 joints, its own gains and 4 ms step (not the MJCF's kp
    75 / 20 / 2 and 2 ms), an IMU gaitevo adds at the pelvis site, touch sensors fitted
    to its foot boxes; the human channels reach the legs, waist and arms."""
    spec = load_robot(MODELS["g1"])
    assert spec.name == "g1" and spec.n_joints == 29
    m = load_model(spec)
    assert m.opt.timestep == pytest.approx(0.004)
    kp = dict(zip(spec.joint_names, m.actuator_gainprm[:, 0]))
    assert kp["left_ankle_roll_joint"] == 150 and kp["left_wrist_yaw_joint"] == 10
    np.testing.assert_array_equal(m.actuator_biasprm[:, 1], -m.actuator_gainprm[:, 0])
    for name in spec.imu.values():
        assert name == spec.imu.get("site") or m.sensor(name).id >= 0
    assert {"l_knee", "r_hip_roll", "waist_pitch", "l_elbow"} <= {
        e.channel for e in spec.joint_map.values()}
    assert len(spec.gait_joints()) == 10


def test_a_robot_yaml_names_what_is_wrong_with_its_gains(tmp_path):
    src = (load_robot(MODELS["g1"]).source).read_text()
    bad = tmp_path / "g1.gaitevo.yaml"
    bad.write_text(src.replace('"*_wrist_*":   {kp: 10, kv: 0.1}', '"*_wrist_*":   {kp: -1}')
                   .replace("mjcf: menagerie:unitree_g1", f"mjcf: {MODELS['g1']}"))
    with pytest.raises(Exception, match=r"gains\.\*_wrist_\*\.kp"):
        load_robot(bad)
    bad.write_text(src.replace('"*_wrist_*"', '"*_thumb_*"')
                   .replace("mjcf: menagerie:unitree_g1", f"mjcf: {MODELS['g1']}"))
    with pytest.raises(Exception, match="matches no actuated joint"):
        load_robot(bad)


def test_a_stance_lean_stands_the_g1_its_reference_pose_falls_backward_without():
    """``stance_lean_rad`` leans every frame of the reference forward over the ankles
    (ankle pitch ``-lean``, nothing else); the G1's ankles sit at its soles' heels, so
    its bent-knee stance held on its own falls backward within 1.5 s, and stands 3 s
    leaned 0.08 rad (native MuJoCo, the reference's first pose, its controls held)."""
    import mujoco
    base = load_robot(MODELS["g1"])
    out = {}
    for lean in (0.0, 0.08):
        spec = dataclasses.replace(base, stance_lean_rad=lean)
        ref = normative_reference(spec, ReferenceOptions(ramp_in_s=1e9))
        out[lean] = np.asarray(ref.arrays.q)
        pb = make_problem(spec, ref, EpisodeConfig(duration_s=3.0), backend="native")
        m, torso = pb.model, pb.layout.torso_body
        d = mujoco.MjData(m)
        d.qpos[:] = pb.qpos0
        d.ctrl[:] = out[lean][0]
        mujoco.mj_forward(m, d)
        x0, up = d.qpos[0], []
        for _ in range(int(3.0 / m.opt.timestep)):
            mujoco.mj_step(m, d)
            up.append(d.xmat[torso, 8])
        if lean == 0:
            assert min(up[: int(1.5 / m.opt.timestep)]) < 0.7 and d.qpos[0] < x0 - 0.3
        else:
            assert min(up) > 0.95 and abs(d.qpos[0] - x0) < 0.05
    moved = np.flatnonzero(np.any(out[0.08] != out[0.0], axis=0))
    assert sorted(base.joint_names[j] for j in moved) == ["left_ankle_pitch_joint",
                                                         "right_ankle_pitch_joint"]
    np.testing.assert_allclose(out[0.08][:, moved], out[0.0][:, moved] - 0.08, atol=1e-6)


@pytest.mark.parametrize("name", MODELS)
def test_a_capture_retargets_to_the_robot(name):
    """CMU 35_01 on the robot: every leg joint moves, none is pinned at its range."""
    spec = load_robot(MODELS[name])
    ref = build_reference([ASF, AMC], spec, ReferenceOptions())
    q = ref.arrays.q
    legs = spec.gait_joints()
    assert np.all(np.ptp(q[:, legs], axis=0) > np.deg2rad(2))
    assert max(ref.meta["clipped_fraction"][spec.joint_names[j]] for j in legs) < 0.2
    assert ref.distance_m(q.shape[0]) > 0.5 * spec.leg_length_m * 20 / ref.stride_s * 0.5


@pytest.mark.slow
@pytest.mark.parametrize("name", MODELS)
def test_mjx_and_native_agree_on_the_robot(name):
    """Eight controllers near the no-correction one, 1.2 s, a push of 0.3 m/s at
    0.5 s: MJX (float32) and native MuJoCo (float64) fall within one control step of
    each other (the G1: two; of its eight, seven agree to 1e-7 s and one falls at
    1.16 s in MJX, 1.18 s natively) and travel within 2 cm (the G1, twice the size and
    falling in other steps: 4 cm; measured 2.2 cm)."""
    _agree(name, "jax")


@pytest.mark.slow
@pytest.mark.parametrize("name", MODELS)
@NEEDS_WARP
def test_mujoco_warp_and_native_agree_on_the_robot(name):
    """The same on MuJoCo Warp (``physics.impl: warp``; warp-lang runs on a CPU too),
    whose constraint rows a world are sized by :func:`constraint_rows` (on its own
    default, 64, the standing OP3's 84 rows do not fit)."""
    from mujoco import mjx
    from gaitevo.rollout.mjx_backend import put_model
    spec = load_robot(MODELS[name])
    pb = make_problem(spec, normative_reference(spec), EpisodeConfig(duration_s=1.0),
                      backend="mjx", physics=PhysicsConfig(impl="warp"))
    mx, d = put_model(pb)
    d = jax.jit(mjx.forward)(mx, d.replace(qpos=jax.numpy.asarray(pb.qpos0, "float32")))
    assert 0 < int(d._impl.nefc) <= d._impl.njmax  # the standing OP3: 84 rows of 224
    _agree(name, "warp")


def _agree(name, impl):
    spec = load_robot(MODELS[name])
    # the stride the tolerances were measured at: at the default's 1.2 leg lengths the
    # falls are harder, and one of the OP3's eight ends 3.2 cm apart (MJX-JAX)
    ref = normative_reference(spec, ReferenceOptions(stride_legs=0.8))
    ep = EpisodeConfig(duration_s=1.2, fall=FallConfig(max_lag_m=float("inf")),
                       perturb=PerturbConfig(push_dv_mps=(0.3, 0.3), push_every_s=0.5))
    pol = PolicyConfig(velocity=True)
    rng = np.random.default_rng(0)
    pb = make_problem(spec, ref, ep, policy=pol, physics=AGREEING, backend="native")
    base = init_params(pol, pb.n_obs, rng)
    P = (base + 0.02 * rng.normal(size=(8, pb.n_params))).astype(np.float32)
    P[0] = base
    out = {}
    for backend in ("native", "mjx"):
        pb = make_problem(spec, ref, ep, policy=pol, backend=backend,
                          physics=dataclasses.replace(AGREEING, impl=impl))
        F, d = make_evaluator(pb, backend=backend)(P, jax.random.key(2))
        out[backend] = (np.asarray(F), {k: np.asarray(v) for k, v in d.items()})
    (Fn, dn), (Fm, dm) = out["native"], out["mjx"]
    steps = 2 if name == "g1" else 1
    assert np.max(np.abs(dm["duration_s"] - dn["duration_s"])) <= steps * pb.dt + 1e-6
    assert np.sum(np.abs(dm["duration_s"] - dn["duration_s"]) > 1e-5) <= 2
    assert np.max(np.abs(dm["distance_m"] - dn["distance_m"])) < (0.04 if name == "g1" else 0.02)
    np.testing.assert_allclose(Fm[:, :2], Fn[:, :2], atol=0.02)


@pytest.mark.parametrize("name", ["qrio", *MODELS])
def test_the_constraint_rows_bound_holds_while_the_robot_steps(name):
    """:func:`constraint_rows`, MuJoCo Warp's rows a world, is at least what native
    MuJoCo uses while the robot plays its reference (pushed, falling, feet touching);
    the OP3 needs more than MuJoCo Warp's own default of 64."""
    import mujoco
    from gaitevo.rollout.mjx_backend import constraint_rows
    spec = load_robot(MODELS.get(name, name))
    ref = normative_reference(spec)
    pb = make_problem(spec, ref, EpisodeConfig(duration_s=4.0), backend="native")
    m = pb.model
    d = mujoco.MjData(m)
    d.qpos[:] = pb.qpos0
    rows = 0
    for t in range(pb.n_steps):
        d.ctrl[:] = ref.arrays.q[t]
        d.xfrc_applied[m.body(spec.torso_body).id, 1] = \
            40.0 * m.body_subtreemass[0] if t % 50 < 3 else 0
        for _ in range(pb.substeps):
            mujoco.mj_step(m, d)
            rows = max(rows, d.nefc)
    assert rows <= constraint_rows(m)  # measured: QRIO 32 of 54, OP3 84 of 212, G1 61 of 114
    if name == "op3":
        assert rows > 64


def test_the_built_in_g1_without_menagerie_says_how_to_get_it(monkeypatch):
    import builtins
    real = builtins.__import__

    def no_menagerie(name, *a, **k):
        if name == "mujoco_menagerie":
            raise ImportError(name)
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_menagerie)
    from gaitevo.robot import spec as S
    S._load_spec.cache_clear()
    with pytest.raises(ConfigError, match="mujoco-menagerie"):
        load_robot("g1")
    assert dataclasses.is_dataclass(S.RobotSpec)


@pytest.mark.parametrize("edit, key", [
    (('"*_wrist_*":   {kp: 10, kv: 0.1}', '"*_wrist_*":   {kp: fast}'), r"gains\.\*_wrist_\*\.kp"),
    (("timestep_s: 0.004", "timestep_s: -1"), "timestep_s"),
    (("imu: {site: imu_in_pelvis}", "imu: {site: nowhere}"), "imu.site"),
])
def test_a_bad_robot_setting_is_one_line_and_exit_2(tmp_path, edit, key):
    """The CLI on a robot YAML with a bad gain, step or IMU site: exit 2, one line
    naming the file and the key, no traceback, no run folder left behind."""
    import re
    import subprocess
    import sys
    from conftest import ROOT
    src = load_robot(MODELS["g1"]).source.read_text()
    bad = tmp_path / "scene.gaitevo.yaml"
    bad.write_text(src.replace(*edit).replace("mjcf: menagerie:unitree_g1",
                                              f"mjcf: {MODELS['g1']}"))
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "gaitevo", "run", "configs/smoke.yaml", "--out",
                        str(out), "--set", f"robot={bad}", "--quiet"], capture_output=True,
                       text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr[-2000:]
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(bad.name) in lines[0] and re.search(key, lines[0]), lines
    assert not out.exists()



def test_feet_contact_keeps_the_qrios_feet_apart():
    """``physics.feet_contact`` (the default) adds one pair between the QRIO's foot
    boxes (its model has none, so a walker of gaitevo 0.4's world, without the pair,
    has feet that pass through each other by up to 1.8 cm: the similarity report's
    limits); the OP3's and the G1's feet already collide and keep their pairs. A
    run folder without the key is of that world. Re-simulated with the pair, such a
    walker falls: it needed feet that pass through each other; the GPU recipe's walker
    of the default walks its 20 s with the pair and its feet never overlap by more
    than the contact's softness (it keeps them 8 mm apart)."""
    import mujoco
    from pathlib import Path
    from gaitevo.analysis.standalone import own_world
    from gaitevo.runner.build import open_run, resimulate
    from gaitevo.robot.model import feet_collide
    qrio = load_robot("qrio")
    apart = load_model(qrio, PhysicsConfig(feet_contact=False))
    touching = load_model(qrio)
    assert PhysicsConfig().feet_contact and touching.npair == apart.npair + 1
    assert feet_collide(touching, qrio) and not feet_collide(apart, qrio)
    for robot in ("robotis_op3", "unitree_g1"):
        spec = load_robot(str(SHARED / "robots" / robot / "scene.xml"))
        assert load_model(spec).npair == load_model(
            spec, PhysicsConfig(feet_contact=False)).npair and feet_collide(load_model(spec), spec)
    results = Path(__file__).resolve().parents[1] / "results"

    def feet(run, contact):
        """Re-simulated in its own world: the deepest overlap of the feet (m), the share
        of frames they overlap by more than 2 mm, and the time walked."""
        files = open_run(run)
        cfg = own_world(files.cfg)
        cfg = dataclasses.replace(cfg, physics=dataclasses.replace(cfg.physics,
                                                                   feet_contact=contact))
        res = resimulate(cfg, files.ref, files.X[:1], "native", record=True)
        _, qpos = res.recorder.motion(0)
        m = res.problem.model
        d, fromto = mujoco.MjData(m), np.zeros(6)
        boxes = [m.geom(n).id for n in ("l_foot", "r_foot")]
        gaps = []
        for q in qpos:
            d.qpos[:] = q
            mujoco.mj_kinematics(m, d)
            gaps.append(mujoco.mj_geomDistance(m, d, *boxes, 0.05, fromto))
        gaps = np.array(gaps)
        return -gaps.min(), np.mean(gaps < -0.002), res.row(0)["duration_s"]
    old = OLD_WORLD  # 0.4's world (measured: 1.8 cm, 14 %; 1.28 s)
    assert not open_run(old).cfg.physics.feet_contact  # its config.yaml has no such key
    deep, share, walked = feet(old, False)
    assert deep > 0.01 and share > 0.1 and walked == pytest.approx(20.0)
    assert feet(old, True)[2] < 10.0  # it needed feet that pass through each other
    new = results / "qrio_gpu"  # a walker of the default, feet that collide
    assert open_run(new).cfg.physics.feet_contact
    deep, share, walked = feet(new, True)
    assert deep < 0.002 and share == 0 and walked == pytest.approx(20.0)

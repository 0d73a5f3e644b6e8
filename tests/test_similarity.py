"""Gait similarity: the human's figures from real captures, the robot's from real
walkers, one set of definitions; and the ``human`` objective, checked against
a recorded episode."""

import json

import numpy as np
import pytest
from conftest import OLD_WORLD, ROOT

RESULTS = ROOT / "results"


def test_human_figures_of_a_real_capture_are_human():
    """CMU 35_01 (an adult's normal walk): clinical normal ranges."""
    from gaitevo.mocap.data import resolve_files
    from gaitevo.reference.gait_metrics import gait_metrics
    from gaitevo.reference.capture import human_walk
    from gaitevo.robot import load_robot
    h = human_walk([str(p) for p in resolve_files(["cmu:35_01"])], load_robot("qrio"))
    m = gait_metrics(h.fs, h.contact, h.feet, h.root, h.leg_m, h.torso_rp)
    assert m["strides"] >= 1
    assert 90 <= m["cadence_spm"] <= 130  # steps a minute
    assert 1.2 <= m["stride_length"] <= 2.0  # leg lengths a stride
    assert 0.55 <= m["stance_left"] <= 0.75 and 0.1 <= m["double_support"] <= 0.4
    assert 0.0 < m["step_width"] < 0.4 and 0.05 < m["foot_clearance"] < 0.4
    assert m["torso_pitch_sway_deg"] < 15 and m["torso_roll_sway_deg"] < 15


def test_dtw():
    from gaitevo.reference.gait_metrics import dtw
    x = np.linspace(0, 2 * np.pi, 101)
    assert dtw(np.sin(x), np.sin(x)) == 0.0
    shifted = np.sin(x - 0.3)
    rmse = np.sqrt(np.mean((np.sin(x) - shifted) ** 2))
    assert dtw(np.sin(x), shifted) < 0.5 * rmse  # a time shift costs DTW little


def test_similarity_of_committed_walkers(tmp_path):
    from gaitevo.analysis.similarity import similarity, write
    s = similarity(RESULTS / "qrio_default", 0)
    assert s["walked_s"] == pytest.approx(20.0)
    assert s["strides"]["robot"] >= 30
    # Froude time scaling: the reference keeps the human's dimensionless stride time
    assert s["summary"]["stride_time_ratio"] == pytest.approx(1.0, abs=0.05)
    assert s["summary"]["heading_deg"] == pytest.approx(-1.90, abs=0.1)  # the last stride's
    assert 0 < s["human_likeness"] < 100 and s["targets"] and s["limits"]
    assert s["gait"]["stride_length"]["z"] < -1  # 0.64 of the human's stride: far short
    # the robot follows its reference more closely than the raw human's curves
    knees = [j for n, j in s["joints"].items() if "knee" in n]
    assert knees and all(j["vs_reference_dtw_deg"] < j["vs_human_dtw_deg"] for j in knees)
    j, png = write(tmp_path, s)
    assert json.loads(j.read_text())["solution"] == 0 and png.stat().st_size > 20_000

    # its feet collide (physics.feet_contact): no overlap to report; a walker of 0.4's
    # first world, without the pair, has feet that pass through each other, measured on
    # the feet's geoms (an independent distance in the next test)
    assert not [x for x in s["limits"] if x["limit"] == "feet overlap"]
    old = similarity(OLD_WORLD, 0)
    lap = [x for x in old["limits"] if x["limit"] == "feet overlap"]
    assert len(lap) == 1 and 0.05 < lap[0]["value"] < 0.5 and 0.002 < lap[0]["depth_m"] < 0.03

    o = similarity(RESULTS / "op3_cmu35", 0)  # the OP3 on CMU 35_01: the capture's own figures
    assert not [x for x in o["limits"] if x["limit"] == "feet overlap"]  # its feet collide
    assert o["human_source"] == "cmu:35_01" and o["strides"]["human"] >= 1  # as the run names it
    assert 90 <= o["metrics"]["cadence_spm"]["human"] <= 130
    assert np.isfinite(o["metrics"]["step_width"]["human"])


def test_human_objective_is_the_rms_distance_to_the_human(tmp_path):
    """The ``human`` objective of a re-simulated controller equals the RMS, over
    its alive steps and all joints, of measured minus the human's angles at
    the reference's phase, computed here from the recorded motion."""

    from gaitevo.runner.build import make_problem_from, make_reference, resimulate
    from gaitevo.runner.config import config_from_dict
    from gaitevo.runner.build import load_robot_of
    cfg = config_from_dict({"objectives": ["duration", "human"], "episode": {
        "duration_s": 2.0, "trials": 1, "perturb": {"push_n": [0, 0], "sensor_noise": 0,
                                                    "init_noise_rad": 0, "friction": [1, 1],
                                                    "mass": [1, 1], "com_m": 0,
                                                    "motor_strength": [1, 1]}},
        "reference": {"duration_s": 3.0}})
    ref = make_reference(cfg, load_robot_of(cfg))
    assert ref.human_cycle is not None and ref.human_cycle.shape[1] == len(ref.joint_names)
    pb = make_problem_from(cfg, ref, "native")
    X = np.zeros((1, pb.n_params), np.float32)
    res = resimulate(cfg, ref, X, "native", record=True)
    _, qpos = res.recorder.motion(0)  # every step simulated, the falling one too
    n = len(qpos)
    q = qpos[:, pb.layout.qpos_joint]
    human = ref.human_at(ref.arrays.phase[:n])
    want = np.sqrt(np.mean((human - q) ** 2))
    got = float(res.F[0, 1])  # a minimised objective: F is its value
    assert got == pytest.approx(want, rel=1e-4)
    assert 0.02 < got < 1.0
    # it differs from the tracking error: the human is not the robot's reference
    assert not np.allclose(human, ref.arrays.q[:n], atol=1e-3)


def test_feet_overlap_is_their_geoms_distance():
    """The measured overlap of ``tests/data/stride16_0_4``'s feet (a walker of gaitevo 0.4's
    first world, whose feet pass through each other) equals the deepest interpenetration
    of their boxes, computed here from the boxes' corners against each other's faces
    in the standalone player's poses (no MuJoCo distance query)."""
    import importlib.util
    import mujoco
    from gaitevo.analysis.similarity import similarity
    ex = OLD_WORLD / "export"
    spec = importlib.util.spec_from_file_location("player", ex / "play_controller.py")
    P = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(P)
    c, m = P.load(ex / "controller.json")
    boxes = [m.geom(n).id for n in ("l_foot", "r_foot")]
    depth = []

    def corners_inside(d, a, b):  # deepest corner of box a inside box b, m (0: none)
        pa, Ra, sa = d.geom_xpos[a], d.geom_xmat[a].reshape(3, 3), m.geom_size[a]
        pb, Rb, sb = d.geom_xpos[b], d.geom_xmat[b].reshape(3, 3), m.geom_size[b]
        signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
        local = (pa + (signs * sa) @ Ra.T - pb) @ Rb  # a's corners in b's frame
        inside = np.min(sb - np.abs(local), axis=1)  # > 0: inside b, by that much
        return max(0.0, inside.max())

    def on_step(t, d, qpos):
        if t >= c["heading_from_step"] - 1:
            return
        depth.append(max(corners_inside(d, *boxes), corners_inside(d, *boxes[::-1])))
    P.play(c, m, on_step=on_step)
    s = similarity(OLD_WORLD, 0)
    lap = [x for x in s["limits"] if x["limit"] == "feet overlap"][0]
    # a corner's depth is at most the boxes' overlap, which the sphere contacts add to
    assert 0 < max(depth) <= lap["depth_m"] + 1e-6
    assert max(depth) > 0.3 * lap["depth_m"]



def test_sway_objective_is_the_torsos_pitch_sway():
    """The ``sway`` objective of a committed walker's episode equals 2 sqrt 2 standard
    deviations of its torso's pitch over the steps past the ramp-in, computed here from
    the recorded motion; it is 90 where no such step was walked."""
    import dataclasses
    import mujoco
    from gaitevo.analysis.standalone import own_world
    from gaitevo.runner.build import open_run, resimulate
    files = open_run(RESULTS / "qrio_default")
    cfg = dataclasses.replace(own_world(files.cfg), objectives=("duration", "sway"))
    res = resimulate(cfg, files.ref, files.X[:1], "native", record=True)
    _, qpos = res.recorder.motion(0)
    pb = res.problem
    m, d = pb.model, mujoco.MjData(pb.model)
    pitch = []
    for q in qpos[pb.ramp_steps:]:
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        pitch.append(-np.arcsin(d.xmat[pb.layout.torso_body].reshape(3, 3)[2, 0]))
    want = 2 * np.sqrt(2) * np.degrees(np.std(pitch))
    assert float(res.F[0, 1]) == pytest.approx(want, rel=1e-3)
    assert 8 < want < 15  # 3.34 times the human's 3.2 deg (docs/RESULTS.md)
    short = dataclasses.replace(cfg, episode=dataclasses.replace(cfg.episode, duration_s=0.5))
    assert float(resimulate(short, files.ref, files.X[:1], "native").F[0, 1]) == 90.0

"""Gait similarity: the human's figures from real captures, the robot's from real
walkers, one set of definitions; and the ``human`` objective, checked against
a recorded episode."""

import json

import numpy as np
import pytest
from conftest import ROOT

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
    assert s["summary"]["heading_deg"] == pytest.approx(-0.82, abs=0.1)  # the last stride's
    assert 0 < s["human_likeness"] < 100 and s["targets"] and s["limits"]
    assert s["gait"]["stride_length"]["z"] < -1  # 0.64 of the human's stride: far short
    # the robot follows its reference more closely than the raw human's curves
    knees = [j for n, j in s["joints"].items() if "knee" in n]
    assert knees and all(j["vs_reference_dtw_deg"] < j["vs_human_dtw_deg"] for j in knees)
    j, png = write(tmp_path, s)
    assert json.loads(j.read_text())["solution"] == 0 and png.stat().st_size > 20_000

    o = similarity(RESULTS / "op3_cmu35", 0)  # the OP3 on CMU 35_01: the capture's own figures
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

"""The human-likeness score: one set of gait features for the human and the robot,
measured on real captures and real re-simulated walkers."""

import math

import numpy as np
import pytest
from conftest import ROOT

RESULTS = ROOT / "results"


def _robot_side_stats(walk):
    """The human's frames through the episode's own accumulation
    (:func:`gaitevo.rollout.logic.stats_update` with each frame's gait inputs)."""
    from gaitevo.objectives import EpisodeStats, StepInputs
    from gaitevo.objectives.gait import GaitStep
    from gaitevo.rollout.logic import stats_update, stats_zero
    sums = stats_zero(np, ())
    root = walk.root
    d = root[-1, :2] - root[0, :2]
    fwd = d / np.linalg.norm(d)
    z = np.zeros(1)
    for t in range(len(root) - 1):
        g = GaitStep(1.0, walk.contact[t].astype(float),
                     walk.feet[t] if walk.feet is not None else np.zeros((2, 3)),
                     walk.yaw[t] if walk.yaw is not None else math.atan2(fwd[1], fwd[0]),
                     walk.torso_rp[t] if walk.torso_rp is not None else np.zeros(2),
                     (root[t + 1, :2] - root[t, :2]) @ fwd, 0.0)
        sums = stats_update(np, sums, np.array(True), StepInputs(z, z, z, z, z, 0.02, None, g))
    n = len(root) - 1
    return EpisodeStats(np.array(float(n)), np.array(0.0), np.array(0.0), np.array(0.0),
                        np.array(0.0), sums)


@pytest.mark.parametrize("capture", ["cmu:35_01", "data:mocap/more/16.asf+data:mocap/more/16_15.amc",
                                     "builtin"])
def test_the_humans_own_walk_scores_100_through_the_robots_code(capture):
    """Every feature the episode measures comes out as the human's own (ratio 1,
    difference 0), and the score 100, when the capture's motion goes through
    the robot-side code."""
    from gaitevo.mocap.data import resolve_files
    from gaitevo.objectives import EpisodeContext
    from gaitevo.objectives.gait import BY_NAME
    from gaitevo.reference.capture import human_walk
    from gaitevo.reference.human import gait_target
    from gaitevo.robot import load_robot
    files = [] if capture == "builtin" else [str(p) for p in resolve_files(capture.split("+"))]
    walk = human_walk(files, load_robot("qrio"))
    feats, _, target = gait_target(walk)
    ctx = EpisodeContext(n_steps=len(walk.root), dt_s=1.0 / walk.fs, reference_distance_m=1.0,
                         max_delta_rad=0.3, stride_s=walk.stride_s, leg_m=walk.leg_m,
                         gait_target=target)
    st = _robot_side_stats(walk)
    robot = ctx.gait_features(np, st)
    for name, h, _ in target:
        r = float(robot[name])
        if name in ("step_width", "clearance", "pitch_sway", "roll_sway") and not files:
            continue  # the built-in gait's are the captures' (it has no feet or trunk)
        if BY_NAME[name].log:
            assert r / h == pytest.approx(1.0, abs=1e-9), name
        else:
            assert r - h == pytest.approx(0.0, abs=1e-9), name
    if files:
        assert float(ctx.human_likeness(np, st)) == pytest.approx(100.0, abs=1e-6)
    assert len(target) >= 10 and 1.3 < feats["stride_length"] < 1.9


def test_the_score_formula():
    from gaitevo.objectives.gait import FEATURES, human_likeness, parse_target, target_table
    target = tuple((f.name, 1.0, f.tol) for f in FEATURES)
    at = {f.name: np.array(1.0) for f in FEATURES}
    assert float(human_likeness(np, at, target)) == pytest.approx(100.0)
    one_off = {f.name: np.array(math.e ** f.tol if f.log else 1.0 + f.tol) for f in FEATURES}
    assert float(human_likeness(np, one_off, target)) == pytest.approx(100 / math.sqrt(2))
    worse = dict(one_off, stride_length=np.array(0.3))
    assert float(human_likeness(np, worse, target)) < float(human_likeness(np, one_off, target))
    assert float(human_likeness(np, dict(at, heading=np.array(np.nan)), target)) > 0
    assert parse_target(target_table(target)) == target
    with pytest.raises(ValueError, match="human_gait.stride_length"):
        parse_target({"stride_length": {"value": -1.0, "tolerance": 0.1}})
    with pytest.raises(ValueError, match="not a gait feature"):
        parse_target({"cadence": {"value": 1.0, "tolerance": 0.1}})


def test_a_walker_that_drifts_or_limps_scores_worse_than_one_that_does_not():
    """Three committed walkers of the built-in gait, re-simulated in the robot's own world:
    the one that turns 23 degrees and drifts 3 m (gaitevo 0.3's GPU walker, kept in
    tests/data/gpu_0_3) scores well below the one that keeps its line (``qrio_default``, 0.4's),
    and the one that keeps one foot down longer than the other (0.3's captures sweep's
    built-in gait, kept in tests/data/limp_0_3) is further from the human in that feature."""
    from gaitevo.analysis.evaluate import evaluate
    from gaitevo.objectives.gait import deviations
    from gaitevo.runner.build import open_run
    straight, drifting, limping = (evaluate(RESULTS / n, native=True) for n in
                                   ("qrio_default", "../tests/data/gpu_0_3",
                                    "../tests/data/limp_0_3"))
    for r in (straight, drifting, limping):
        assert not r["fell"] and r["duration_s"] == pytest.approx(20.0)
    assert abs(drifting["gait_heading"]) > 15 > 5 > abs(straight["gait_heading"])
    assert abs(drifting["gait_lateral"]) > 2 * abs(straight["gait_lateral"])
    assert drifting["human_likeness"] < straight["human_likeness"] - 10
    target = open_run(RESULTS / "qrio_default").ref.meta["human_gait"]
    tgt = tuple((k, v["value"], v["tolerance"]) for k, v in target.items())

    def z(r):
        return float(deviations(np, {k[5:]: np.float64(v) for k, v in r.items()
                                     if k.startswith("gait_")}, tgt)["asymmetry"])
    assert limping["gait_asymmetry"] > straight["gait_asymmetry"] + 5
    assert z(limping) > z(straight) + 0.5


def test_the_heading_is_the_torsos_mean_direction_over_the_last_stride():
    """The torso of a committed walker (``qrio_default``) yaws to and fro with each step;
    the heading gaitevo reports is the mean direction of its yaw over the reference's
    last stride, read here from the recorded motion, and not its yaw at the last step,
    which is several degrees off it."""
    from gaitevo.runner.build import open_run, resimulate
    from gaitevo.rollout.step import stride_steps
    from gaitevo.analysis.standalone import own_world
    from gaitevo.rollout.logic import root_pose
    files = open_run(RESULTS / "qrio_default")
    res = resimulate(own_world(files.cfg), files.ref, files.X[:1], "native", record=True)
    _, q = res.recorder.motion(0)
    _, _, yaw = root_pose(np, q, res.problem.layout.root_qpos)
    k = stride_steps(res.problem)
    assert 20 <= k <= 40 and len(q) == res.problem.n_steps
    mean = np.degrees(np.arctan2(np.sin(yaw[-k:]).sum(), np.cos(yaw[-k:]).sum()))
    row = res.row(0)
    assert row["heading_deg"] == pytest.approx(mean, abs=1e-6)
    assert np.ptp(np.degrees(yaw[-k:])) > 10  # the torso's yaw over one stride
    assert abs(np.degrees(yaw[-1]) - mean) > 3


def test_a_run_folder_written_before_the_score_gets_its_target_from_the_capture():
    """A run folder of gaitevo 0.1 (tests/data/run_0_1, on CMU 35_01): its
    reference.npz has no human_gait; reading the run folder gives it, from the
    capture, the same as a reference built now."""
    from gaitevo.reference import load_reference
    from gaitevo.runner.build import make_reference, open_run, load_robot_of
    run = RESULTS.parent / "tests" / "data" / "run_0_1"
    assert "human_gait" not in load_reference(run / "reference.npz").meta
    files = open_run(run)
    now = make_reference(files.cfg, load_robot_of(files.cfg))
    assert files.ref.meta["human_gait"] == now.meta["human_gait"]

"""Sweeps: grid x zip, shared batched programs, resume, summary."""

import csv
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT

pytestmark = pytest.mark.timeout(900)


@pytest.mark.slow
def test_sweep_groups_resume_and_summary(tmp_path):
    sweep = tmp_path / "s.yaml"
    sweep.write_text(f"""
base: {ROOT / 'configs' / 'smoke.yaml'}
set: {{generations: 4, episode.duration_s: 1.0, backend: native, checkpoint.every: 2}}
grid:
  population: [8, 12]
zip:
  seed: [0, 1]
""")
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "gaitevo", "sweep", str(sweep), "--out", str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.count("group of 2 run(s)") == 2  # population splits shapes; seeds share
    rows = list(csv.DictReader(open(out / "summary.csv")))
    assert len(rows) == 4 and {int(x["group_size"]) for x in rows} == {2}
    assert all(int(x["generations"]) == 4 for x in rows)
    # every generation run and no walker (1 s episodes of a 4-generation search), not exported
    assert {x["status"] for x in rows} == {"finished"}
    assert {x["walker_s"] for x in rows} == {"nan"} and {x["robust"] for x in rows} == {""}
    # A member of a shared program gives what a run of its own gives.
    member = out / "population=8,seed=1"
    solo = tmp_path / "solo"
    r2 = subprocess.run([sys.executable, "-m", "gaitevo", "run", "configs/smoke.yaml", "--out",
                         str(solo), "--quiet", "--set", "generations=4", "--set",
                         "episode.duration_s=1.0", "--set", "backend=native", "--set",
                         "population=8", "--set", "seed=1", "--set", "checkpoint.every=2"],
                        cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r2.returncode == 0, r2.stderr[-2000:]
    with np.load(member / "front.npz") as a, np.load(solo / "front.npz") as b:
        np.testing.assert_array_equal(a["F"], b["F"])
        np.testing.assert_array_equal(a["X"], b["X"])
    # Run again: finished runs are skipped, the summary is the same.
    before = (member / "front.npz").read_bytes()
    r3 = subprocess.run([sys.executable, "-m", "gaitevo", "sweep", str(sweep), "--out", str(out)],
                        cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r3.returncode == 0
    assert (member / "front.npz").read_bytes() == before
    assert list(csv.DictReader(open(out / "summary.csv"))) == rows


def test_a_sweep_row_reads_the_members_walker_and_export(tmp_path):
    """A member that found a walker and was exported (a committed run, as a sweep's
    member folder): its row says when the check passed and the exported walker's
    robustness and own-world walk, and the sweep's page shows them."""
    import json
    import shutil

    from gaitevo.analysis.runs import run_row
    from gaitevo.analysis.sweep import member_row, write_report
    d = tmp_path / "seed=1"
    shutil.copytree(ROOT / "results" / "qrio_default", d)
    run = run_row(d)
    row = member_row("seed=1", 1, d, run)
    last = json.loads((d / "metrics.jsonl").read_text().splitlines()[-1])
    rob = json.loads((d / "export" / "robustness.json").read_text())
    sim = json.loads((d / "export" / "similarity.json").read_text())
    assert row["status"] == "walker" and row["walker_s"] == last["wall_s"]
    assert row["robust"] == "yes"
    assert row["all_at_once"] == rob["kinds"]["all at once"]["walk_share"]
    assert row["own_distance_m"] == sim["distance_m"] != row["best_distance_m"]
    page = write_report(tmp_path, "s", [row], [run]).read_text()
    assert "walker_s" in page and "seed=1/export/report.html" in page


@pytest.mark.slow
def test_a_sweep_exports_its_members_as_a_run_would(tmp_path):
    sweep = tmp_path / "s.yaml"
    sweep.write_text(f"""
base: {ROOT / 'configs' / 'smoke.yaml'}
set: {{generations: 2, episode.duration_s: 1.0, backend: native, export: true}}
zip:
  seed: [0]
""")
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "gaitevo", "sweep", str(sweep), "--out", str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert (out / "seed=0" / "export" / "report.html").is_file()
    (row,) = list(csv.DictReader(open(out / "summary.csv")))
    assert row["robust"] in ("yes", "no") and 0 <= float(row["all_at_once"]) <= 1
    assert "seed=0/export/report.html" in (out / "report.html").read_text()


#: The captures sweep test's settings, the same for its members and their solo runs.
GENERATIONS = 9
CAPTURE_SETS = [f"generations={GENERATIONS}", "backend=native", "checkpoint.every=3",
                "population=12", "episode.trials=2", "episode.duration_s=2.0",
                "reference.duration_s=3.0", "episode.perturb.push_n=[5,15]",
                "episode.perturb.sensor_noise=0.05", "episode.perturb.init_noise_rad=0.02",
                "episode.perturb.friction=[0.8,1.2]", "episode.perturb.mass=[0.9,1.1]",
                "stop_at_walker=true", "walker_worlds=6", "walker_share=0.5",
                "walker_in_batch=true"]
CAPTURES = """
base: {base}
set: {{%s}}
zip:
  reference.files: [[], ["cmu:35_01"]]
  seed: [1, 0]
""" % ", ".join(a.replace("=", ": ", 1) for a in CAPTURE_SETS)


@pytest.mark.slow
def test_a_sweep_of_captures_is_one_batch_whose_members_stop_as_their_solo_runs(tmp_path):
    """Members of other captures share one group (one batch, each reading its own
    reference), in worlds of their own (pushes, sensor and start-pose noise, friction
    and masses randomised, two a controller); one stops at its walker while the other
    goes on, and each ends with its solo run's generation, front and rows, bit for bit."""
    import json
    sweep = tmp_path / "s.yaml"
    sweep.write_text(CAPTURES.format(base=ROOT / "configs" / "smoke.yaml"))
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "gaitevo", "sweep", str(sweep), "--out", str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.count("group of 2 run(s)") == 1
    gens = {}
    for files, seed, label in (("[]", 1, "reference.files=builtin,seed=1"),
                               ("[cmu:35_01]", 0, "reference.files=35_01,seed=0")):
        member, solo = out / label, tmp_path / f"solo{seed}"
        args = [*CAPTURE_SETS, f"seed={seed}", f"reference.files={files}"]
        r2 = subprocess.run([sys.executable, "-m", "gaitevo", "run", "configs/smoke.yaml",
                             "--out", str(solo), "--quiet",
                             *[x for a in args for x in ("--set", a)]],
                            cwd=ROOT, capture_output=True, text=True, timeout=600)
        assert r2.returncode == 0, r2.stderr[-2000:]
        with np.load(member / "front.npz") as a, np.load(solo / "front.npz") as b:
            assert int(a["generation"]) == int(b["generation"])
            gens[seed] = int(a["generation"])
            np.testing.assert_array_equal(a["F"], b["F"])
            np.testing.assert_array_equal(a["X"], b["X"])
        rows = [[json.loads(x) for x in (d / "metrics.jsonl").read_text().splitlines()]
                for d in (member, solo)]
        keep = ("hypervolume", "best_duration_s", "walker_check_share", "horizon_s")
        assert [[x.get(k) for k in keep] for x in rows[0]] == \
            [[x.get(k) for k in keep] for x in rows[1]]
    assert gens[0] < GENERATIONS == gens[1]  # 35_01 stopped at its walker (7), the other ran on
    summary = {x["run"]: x for x in csv.DictReader(open(out / "summary.csv"))}
    assert summary["reference.files=35_01,seed=0"]["status"] == "walker"


def test_one_batch_of_references_takes_one_robot_episode_and_controller(robot):
    """stack_problems: problems of two references stack (member 1 reads its own
    start pose); another episode length is refused, naming what differs."""
    import dataclasses

    from gaitevo.reference import ReferenceOptions, build_reference
    from gaitevo.reference.normative import normative_reference
    from gaitevo.rollout import EpisodeConfig, make_problem
    from gaitevo.rollout.problem import stack_problems
    from gaitevo.rollout.step import tables
    from conftest import AMC, ASF
    opts = ReferenceOptions(duration_s=3.0)
    refs = [normative_reference(robot, opts), build_reference([ASF, AMC], robot, opts)]
    pbs = [make_problem(robot, r, EpisodeConfig(duration_s=1.5), backend="native")
           for r in refs]
    both = stack_problems(pbs)
    assert both.members == tuple(pbs) and stack_problems(pbs[:1]) is pbs[0]
    T = tables(np, both)
    np.testing.assert_array_equal(T.qpos0[1], pbs[1].qpos0)
    np.testing.assert_array_equal(T.q_ref[1], tables(np, pbs[1]).q_ref)
    assert not np.array_equal(T.q_ref[0], T.q_ref[1])
    other = dataclasses.replace(pbs[1], n_steps=pbs[1].n_steps - 1)
    with pytest.raises(ValueError, match="n_steps"):
        stack_problems([pbs[0], other])


def test_a_stopped_members_lanes_leave_the_batch(monkeypatch):
    """Of a group whose first member stopped at its walker, a generation's batch holds
    only the other's episodes and its block of the walker check's (in the batch), and
    that member's state, row and check episodes are those of the generation with every
    lane stepped, bit for bit (MJX compiles a program per batch size: on a GPU a lane
    costs as much frozen as stepped)."""
    import dataclasses

    import jax

    from gaitevo.rollout.native_backend import NativeBackend
    from gaitevo.runner.build import make_reference, resolved
    from gaitevo.runner.config import load_config
    from gaitevo.runner.loop import initial_population
    from gaitevo.runner.run import make_engine
    from gaitevo.runner.shipped import config_path
    from gaitevo.runner.walker_check import WalkerCheck
    from gaitevo.robot import load_robot
    cfg = resolved(load_config(config_path("smoke"), [
        "backend=native", "population=6", "episode.duration_s=0.6", "episode.trials=2",
        "episode.perturb.push_n=[5,15]", "stop_at_walker=true", "walker_worlds=4",
        "walker_candidates=1", "walker_in_batch=true"]))
    cfgs = [cfg, dataclasses.replace(cfg, seed=1)]
    engine = make_engine(cfgs, make_reference(cfg, load_robot()))
    assert engine.extra_E == 2 * 4
    states, _ = engine.run_initial([initial_population(c, engine.pb) for c in cfgs])
    plan = WalkerCheck(engine, cfg).plan(states, 0, due=[False, True])
    sizes, real = [], NativeBackend.episodes

    def spy(self, X, *a, **k):
        sizes.append(X.shape[0])
        return real(self, X, *a, **k)
    monkeypatch.setattr(NativeBackend, "episodes", spy)
    every, rows, xs = engine.step_with(states, 1, plan)
    some, rows_some, xs_some = engine.step_with(states, 1, plan, stopped=[True, False])
    assert sizes == [2 * 6 * 2 + 2 * 4, 6 * 2 + 4]

    def same(a, b):
        return jax.tree_util.tree_all(jax.tree_util.tree_map(
            lambda x, y: bool(np.array_equal(x, y)), a, b))
    assert same(every[1], some[1])
    assert {k: float(v) for k, v in rows[1].items()} == \
        {k: float(v) for k, v in rows_some[1].items()}
    assert same(jax.tree_util.tree_map(lambda a: np.asarray(a)[4:], xs),
                jax.tree_util.tree_map(lambda a: np.asarray(a)[4:], xs_some))
    assert float(rows_some[0]["physics_steps"]) == 0.0  # its lanes ran nowhere
    assert not np.asarray(xs_some.alive_steps)[:4].any()

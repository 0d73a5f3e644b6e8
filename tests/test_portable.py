"""Run folders that travel: copied outside the repository (the robot a file outside
every data folder), a run folder still exports, evaluates, resumes and loads with the
same numbers; and the export says which front points re-simulation dominates."""

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml
from conftest import ROOT, SHARED

pytestmark = pytest.mark.timeout(900)

OP3 = SHARED / "robots" / "robotis_op3"
TINY = ["--set", "population=8", "--set", "generations=2", "--set", "episode.duration_s=1.0",
        "--set", "checkpoint.every=2", "--set", "backend=native", "--quiet"]


def cli(*args, cwd=ROOT):
    r = subprocess.run([sys.executable, "-m", "gaitevo", *args], capture_output=True,
                       text=True, timeout=600, cwd=cwd)
    assert r.returncode == 0, r.stderr[-3000:]
    return r


def _numbers(run_dir):
    """What export, evaluate and load_run say of a run folder."""
    import gaitevo
    ev = json.loads(cli("evaluate", str(run_dir), "--solution", "0", "--native",
                        "--json").stdout)
    cli("export", str(run_dir), "--no-video", "--robustness-trials", "0")
    rows = (run_dir / "export" / "front.csv").read_text()
    run = gaitevo.load_run(run_dir)
    return ev, rows, run.X.tolist(), run.F.tolist()


@pytest.mark.slow
def test_a_copied_run_folder_gives_the_same_numbers(tmp_path):
    robot = tmp_path / "my_robot"  # the OP3, but as a user's own file outside any data folder
    shutil.copytree(OP3, robot)
    made = tmp_path / "made" / "run"
    cli("run", "configs/smoke.yaml", "--out", str(made), "--set", f"robot={robot}/scene.xml",
        *TINY)
    cfg = yaml.safe_load((made / "config.yaml").read_text())
    assert cfg["robot"] == "robot/scene.xml" and (made / "robot" / "scene.xml").is_file()
    before = _numbers(made)
    moved = tmp_path / "elsewhere" / "deep" / "run"
    moved.parent.mkdir(parents=True)
    shutil.move(str(made), moved)
    shutil.rmtree(robot)  # the original model is gone: the folder has its copy
    assert _numbers(moved) == before
    cli("resume", str(moved), "--generations", "4", "--quiet")
    with np.load(moved / "front.npz") as z:
        assert int(z["generation"]) == 4


def test_a_run_inside_its_robots_folder_copies_the_robot_not_itself(tmp_path):
    """Runs kept in the robot's own folder (its runs/ beside scene.xml): the run folder
    copies the robot once, without itself or the earlier runs there."""
    robot = tmp_path / "my_robot"
    shutil.copytree(OP3, robot)
    for name in ("a", "b"):
        cli("run", "configs/smoke.yaml", "--out", str(robot / "runs" / name), "--set",
            f"robot={robot}/scene.xml", *TINY)
    copy = robot / "runs" / "b" / "robot"
    assert (copy / "scene.xml").is_file()
    assert not [p for p in (copy / "runs").rglob("*") if p.is_file()]
    assert sorted(p.name for p in copy.iterdir() if p.is_file()) == sorted(
        p.name for p in OP3.iterdir() if p.is_file())


def test_the_committed_op3_run_names_its_robot_by_data_name(tmp_path):
    """results/op3_cmu35 names the workspace's OP3 as data:robots/...: copied outside the
    repository (from another working folder), it re-simulates as in place."""
    cfg = yaml.safe_load((ROOT / "results" / "op3_cmu35" / "config.yaml").read_text())
    assert cfg["robot"] == "data:robots/robotis_op3/scene.xml"
    copy = tmp_path / "op3"
    shutil.copytree(ROOT / "results" / "op3_cmu35", copy)
    args = ["evaluate", "--solution", "0", "--native", "--json"]
    here = json.loads(cli(args[0], str(ROOT / "results" / "op3_cmu35"), *args[1:]).stdout)
    there = json.loads(cli(args[0], str(copy), *args[1:], cwd=tmp_path).stdout)
    assert here == there and here["duration_s"] == pytest.approx(20.0)


def test_export_marks_points_that_re_simulation_dominates(tmp_path):
    """A front point scored at a shorter horizon can be dominated once re-simulated:
    the export keeps it, marks it on_front false and says so in one line."""
    run = tmp_path / "run"
    cli("run", "configs/smoke.yaml", "--out", str(run), *TINY,
        "--set", "reference.stride_legs=0.8")
    with np.load(run / "front.npz") as z:
        data = dict(z)
    base = np.zeros_like(data["X"][:1])
    rng = np.random.default_rng(0)
    # The no-correction controller walks the 1 s episode (of a 0.8-leg-length stride;
    # of 1.2 it falls at 0.82 s) with zero correction: it dominates any other 1 s walker,
    # whatever the run claimed of them.
    noisy = base + 0.05 * rng.normal(size=(2, base.shape[1])).astype(np.float32)
    data["X"] = np.concatenate([base, noisy]).astype(np.float32)
    data["F"] = np.array([[-1.0, 0.0], [-1.0, -0.5], [-0.5, -1.0]], np.float32)
    np.savez(run / "front.npz", **data)
    r = cli("export", str(run), "--no-video", "--robustness-trials", "0")
    import pandas as pd
    df = pd.read_csv(run / "export" / "front.csv")
    assert df["duration_s"][0] == pytest.approx(1.0) and df["mean_correction_rad"][0] == 0
    assert bool(df["on_front"][0]) and (df["mean_correction_rad"][1:] > 0).all()
    assert not df["on_front"][1:].any()
    assert "2 of 3 front solutions are dominated when re-simulated" in r.stdout


def test_a_run_folder_written_by_an_earlier_version_evaluates_and_exports(tmp_path):
    """``tests/data/run_0_1``: a run of gaitevo 0.1 on cmu:35_01 (its metrics without
    physics steps, walker checks or human-likeness; its reference without the human's gait
    cycle or gait): it lists, evaluates and exports, and gets its human-likeness from the
    capture."""
    run = tmp_path / "old"
    shutil.copytree(ROOT / "tests" / "data" / "run_0_1", run)
    ev = json.loads(cli("evaluate", str(run), "--json").stdout)
    assert ev["world"] == "own" and not ev["fell"] and ev["human_likeness"] > 0
    assert "old" in cli("runs", str(tmp_path)).stdout
    cli("export", str(run), "--no-video", "--robustness-trials", "2")
    ex = run / "export"
    for f in ("report.html", "front.csv", "controller.json", "robustness.json",
              "similarity.json"):
        assert (ex / f).is_file(), f
    sim = json.loads((ex / "similarity.json").read_text())
    assert sim["human_likeness"] == pytest.approx(ev["human_likeness"])
    # no human's gait cycle in that reference: the joints are not scored, the rest is
    assert sim["gait"]["joints"]["z"] is None and sim["gait"]["stride_length"]["z"] < 0

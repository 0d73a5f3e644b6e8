"""Runs users launch: configs, run/resume with checkpoints, kills, locks, export, evaluate."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import AMC, ASF, ROOT

from gaitevo.cli import main

pytestmark = pytest.mark.timeout(900)

SMALL = ["--set", "population=8", "--set", "generations=6", "--set", "episode.duration_s=1.0",
         "--set", "checkpoint.every=2", "--set", "backend=native", "--quiet"]


def cli(*args, env=None, timeout=600):
    e = dict(os.environ, **(env or {}))
    return subprocess.run([sys.executable, "-m", "gaitevo", *args], capture_output=True,
                          text=True, timeout=timeout, env=e, cwd=ROOT)


def write_cfg(tmp_path, text):
    p = tmp_path / "c.yaml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("text,needle", [
    ("episode:\n  duraton_s: 2\n", "unknown key 'episode.duraton_s' (did you mean 'episode.duration_s'?)"),
    ("population: abc\n", "population: expected an integer, got 'abc'"),
    ("population: 7\n", "population: must be even and >= 4"),
    ("episode:\n  fall:\n    tilt_rad: -1\n", "episode.fall.tilt_rad: must be in (0, pi)"),
    ("controller:\n  hidden: 16\n", "controller.hidden: expected a list"),
    ("objectives: [duration, speed]\n", "objectives: unknown objective 'speed'"),
    ("algorithm:\n  name: pso\n", "algorithm.name: one of nsga2"),
    ("populaton: 8\n", "unknown key 'populaton' (did you mean 'population'?)"),
    ("reference:\n  files: [nope.asf, nope.amc]\n", "nope.asf: file not found"),
    ("controller:\n  symmetric: true\n  joints: [l_hip_pitch, r_hip_pitch, l_ankle_roll]\n",
     "controller.symmetric: l_ankle_roll is corrected but not its mirror twin r_ankle_roll"),
    ("[1, 2]\n", "a config must be a mapping"),
    ("a: [1, 2\n", "invalid YAML"),
])
def test_bad_config_one_line(tmp_path, capsys, text, needle):
    cfg = write_cfg(tmp_path, text)
    rc = main(["run", str(cfg), "--out", str(tmp_path / "run"), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and needle in err, err
    assert not (tmp_path / "run" / "checkpoints").exists()


def test_set_override_errors(tmp_path, capsys):
    cfg = ROOT / "configs" / "smoke.yaml"
    # A bad value given by --set is reported against that flag, not the config file.
    assert main(["run", str(cfg), "--set", "episode.duration_s=abc", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert ("error: --set episode.duration_s=abc: episode.duration_s: expected a number, got 'abc'"
            in err) and "smoke.yaml" not in err
    assert main(["run", str(cfg), "--set", "episod.duration_s=1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--set episod.duration_s=1: unknown key" in err and "did you mean 'episode'" in err
    # A check across keys names the --set of the key it is about.
    assert main(["run", str(cfg), "--set", "controller.phase_velocity=true",
                 "--set", "controller.velocity=false", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--set controller.phase_velocity=true: controller.phase_velocity: needs velocity" in err
    # A bad value in the file itself still names the file.
    bad = write_cfg(tmp_path, "population: abc\n")
    assert main(["run", str(bad), "--set", "seed=1", "--out", str(tmp_path / "r")]) == 2
    assert f"{bad}: population: expected an integer" in capsys.readouterr().err
    assert main(["run", str(tmp_path / "missing.yaml")]) == 2
    assert "missing.yaml: file not found" in capsys.readouterr().err


def test_warp_without_warp_lang_is_one_line(tmp_path, capsys):
    """physics.impl: warp on a machine without warp-lang: one line naming the key and
    what to install, exit 2, no run folder (MJX itself raises a RuntimeError)."""
    import importlib.util
    if importlib.util.find_spec("warp") is not None:
        pytest.skip("warp-lang is installed here")
    out = tmp_path / "run"
    rc = main(["run", "smoke", "--set", "backend=mjx", "--set", "physics.impl=warp",
               "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert "physics.impl: warp needs warp-lang" in err and "Traceback" not in err
    assert "gaitevo[gpu]" in err  # the extra that installs it
    assert not out.exists()


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("full") / "run"
    r = cli("run", "configs/smoke.yaml", "--out", str(out), *SMALL)
    assert r.returncode == 0, r.stderr[-3000:]
    return out


def front(run_dir):
    with np.load(Path(run_dir) / "front.npz") as z:
        return z["X"], z["F"]


def test_run_directory_layout(full_run):
    for f in ("config.yaml", "reference.npz", "metrics.jsonl", "metrics.csv", "front.npz"):
        assert (full_run / f).exists(), f
    cfg = yaml.safe_load((full_run / "config.yaml").read_text())
    assert cfg["population"] == 8 and cfg["episode"]["duration_s"] == 1.0
    rows = [json.loads(l) for l in (full_run / "metrics.jsonl").read_text().splitlines()]
    assert [r["generation"] for r in rows] == list(range(7))
    for r in rows:
        assert {"hypervolume", "best_duration_s", "front_size", "steps_per_s", "wall_s"} <= set(r)
    # Elitism keeps each objective's extreme (infinite crowding), so the best
    # walking time never drops (hypervolume may: NSGA-II's truncation is not
    # hypervolume-monotone).
    best = [r["best_duration_s"] for r in rows]
    assert all(b >= a - 1e-9 for a, b in zip(best, best[1:]))
    assert rows[-1]["hypervolume"] > 0
    steps = sorted(int(p.name) for p in (full_run / "checkpoints").iterdir() if p.name.isdigit())
    assert steps == [4, 6]  # every 2, max_to_keep 2


def test_resume_after_sigkill_during_chunk(tmp_path, full_run):
    out = tmp_path / "run"
    # killed (SIGKILL) right after generation 3, between the checkpoints of 2 and 4
    r = cli("run", "configs/smoke.yaml", "--out", str(out), *SMALL,
            env={"GAITEVO_TEST_KILL_AFTER": "3"})
    assert r.returncode == -signal.SIGKILL
    # Killed mid-chunk: front.npz is the last checkpoint's, not the finished run's.
    assert int(np.load(out / "front.npz")["generation"]) == 2
    r = cli("resume", str(out), "--quiet")
    assert r.returncode == 0, r.stderr[-2000:]
    for a, b in zip(front(out), front(full_run)):
        np.testing.assert_array_equal(a, b)


def test_resume_after_sigkill_during_checkpoint_write(tmp_path, full_run):
    out = tmp_path / "run"
    r = cli("run", "configs/smoke.yaml", "--out", str(out), *SMALL,
            env={"GAITEVO_TEST_KILL_IN_SAVE": "4"})
    assert r.returncode == -signal.SIGKILL
    r = cli("resume", str(out), "--quiet")
    assert r.returncode == 0, r.stderr[-2000:]
    for a, b in zip(front(out), front(full_run)):
        np.testing.assert_array_equal(a, b)
    rows = [json.loads(l) for l in (out / "metrics.jsonl").read_text().splitlines()]
    assert [r["generation"] for r in rows] == list(range(7))


def test_corrupt_newest_checkpoint_falls_back(tmp_path, full_run):
    import shutil
    out = tmp_path / "run"
    shutil.copytree(full_run, out)
    newest = out / "checkpoints" / "6"
    for f in newest.rglob("*"):
        if f.is_file() and f.stat().st_size > 0:
            f.write_bytes(b"\x00garbage")
    r = cli("resume", str(out), "--quiet")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "checkpoint 6" in r.stderr and "falling back" in r.stderr
    for a, b in zip(front(out), front(full_run)):
        np.testing.assert_array_equal(a, b)


def test_second_process_refuses(tmp_path, full_run):
    from gaitevo.runner.checkpoint import RunLock
    with RunLock(full_run):
        r = cli("resume", str(full_run), "--quiet")
    assert r.returncode == 2
    assert "in use by another gaitevo process" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_run_refuses_to_overwrite(full_run, capsys):
    before = (full_run / "front.npz").read_bytes()
    assert main(["run", "configs/smoke.yaml", "--out", str(full_run), "--quiet"]) == 2
    assert "already holds a run" in capsys.readouterr().err
    assert (full_run / "front.npz").read_bytes() == before


def test_python_api(tmp_path):
    import gaitevo
    res = gaitevo.run({"population": 8, "generations": 2, "episode": {"duration_s": 0.5},
                       "backend": "native", "stop_at_walker": False, "export": False},
                      out=tmp_path / "api", progress=False)
    assert res.generation == 2 and res.F.shape[1] == 2 and len(res.X) == len(res.F)


def test_time_limit_stops_at_a_checkpoint(tmp_path):
    import gaitevo
    res = gaitevo.run({"population": 8, "generations": 50, "time_limit_s": 1e-3,
                       "checkpoint": {"every": 2}, "episode": {"duration_s": 0.5},
                       "backend": "native", "stop_at_walker": False, "export": False},
                      out=tmp_path / "lim", progress=False)
    assert res.generation == 2 and len(res.history) == 3
    with np.load(tmp_path / "lim" / "front.npz") as z:
        assert int(z["generation"]) == 2


def test_robust_history_re_simulates_each_kept_checkpoints_front(full_run, tmp_path):
    """scripts/robust_history.py: every kept checkpoint's longest walkers in the
    robustness table's worlds; the last one's are front.npz's, scored as
    ``robustness`` scores them."""
    from gaitevo.analysis.robustness import KINDS, robustness
    kinds = ["push 0.14 m/s", "all at once"]
    out = tmp_path / "h.json"
    r = subprocess.run([sys.executable, "scripts/robust_history.py", str(full_run), "--top",
                        "2", "--trials", "3", "--kinds", *kinds, "--json", str(out)],
                       capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-3000:]
    h = json.loads(out.read_text())
    assert sorted({x["generation"] for x in h["rows"]}) == [4, 6]  # max_to_keep 2
    X, F = front(full_run)  # generation 6's
    last = [x for x in h["rows"] if x["generation"] == 6]
    d = -F[:, 0]
    assert [x["solution"] for x in last] == list(np.lexsort((F[:, 1], -d))[:2])
    for x in last:
        np.testing.assert_array_equal(np.float32(x["X"]), X[x["solution"]])
        want = robustness(full_run, x["solution"], 3, 0, kinds={k: KINDS[k] for k in kinds})
        assert x["shares"] == {k: v["walk_share"] for k, v in want["kinds"].items()}
    bad = subprocess.run([sys.executable, "scripts/robust_history.py", str(full_run),
                          "--kinds", "push 11 N"], capture_output=True, text=True,
                         timeout=600, cwd=ROOT)
    assert bad.returncode == 2 and "push 11 N" in bad.stderr and "Traceback" not in bad.stderr


def _population(run_dir, step=None):
    """``(X, F)`` of a run's whole population at checkpoint ``step`` (newest: None)."""
    from gaitevo.runner.run import read_checkpoints
    ck, abstract = read_checkpoints(run_dir)
    state, _ = ck.restore(ck.steps()[-1] if step is None else step, abstract, host=True)
    ck.close()
    return np.asarray(state.algo.X), np.asarray(state.algo.F)


def test_init_from_seeds_the_first_population_with_the_sources_walkers(full_run, tmp_path):
    """``init_from``: the first population is the source run's newest population,
    longest walkers first, and noisy copies of them past its size; a source of
    other weights is refused in one line, leaving nothing behind."""
    out = tmp_path / "seeded"
    r = cli("run", "configs/smoke.yaml", "--out", str(out), *SMALL, "--set", "generations=0",
            "--set", "population=12", "--set", f"init_from={full_run}",
            "--set", "algorithm.init_sigma=0.01")
    assert r.returncode == 0, r.stderr[-3000:]
    Xs, Fs = _population(full_run)  # generation 6, 8 controllers
    order = np.lexsort((Fs[:, 1], Fs[:, 0]))  # minimised: -duration, then modification
    X0, _ = _population(out, 0)
    assert len(Xs) == 8 and len(X0) == 12
    np.testing.assert_array_equal(X0[:8], Xs[order])
    d = X0[8:] - Xs[order][:4]
    assert 0.003 < d.std() < 0.03 and np.abs(d).max() < 0.1  # neighbours, noise 0.01
    bad = tmp_path / "bad"
    r = cli("run", "configs/smoke.yaml", "--out", str(bad), *SMALL, "--set",
            f"init_from={full_run}", "--set", "controller.velocity=true")
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1 and "Traceback" not in r.stderr, r.stderr
    assert f"init_from: {full_run}: its controllers have" in err[0] and not bad.exists()


def test_export_and_evaluate(full_run):
    import pandas as pd

    from gaitevo.mocap import amc_kinematics, read_amc, read_asf
    r = cli("export", str(full_run))
    assert r.returncode == 0, r.stderr[-2000:]
    ex = full_run / "export"
    df = pd.read_csv(ex / "front.csv")
    X, F = front(full_run)
    assert len(df) == len(F)
    assert {"run_walking_time_s", "run_modification_rad", "duration_s", "fell", "distance_m",
            "heading_deg", "mean_correction_rad"} <= set(df.columns)
    np.testing.assert_allclose(df["run_walking_time_s"], -F[:, 0] * 1.0, atol=1e-6)  # the run's
    js = json.loads((ex / "front.json").read_text())
    assert len(js["solutions"]) == len(F)
    amcs = sorted(ex.glob("solution_*.amc"))
    assert amcs and (ex / "robot.asf").exists()
    sk = read_asf(ex / "robot.asf")
    mo = read_amc(amcs[0], sk)
    k = int(amcs[0].stem.split("_")[1])
    joints = pd.read_csv(ex / f"joints_{k}.csv")
    assert mo.n_frames == int((len(joints) - 1) * 0.02 * 120) + 1  # resampled to 120 Hz
    # The AMC holds the achieved angles.
    np.testing.assert_allclose(mo.channels["l_knee"][::12, 0],  # 120 Hz: every 12th is 0.1 s
                               joints["achieved_l_knee_rad"][::5], atol=1e-5)
    kin = amc_kinematics(mo)
    assert np.all(np.isfinite(kin.end))
    for f in ("front.png", "hypervolume.png", f"joints_{k}.png", f"video_{k}.mp4"):
        assert (ex / f).stat().st_size > 1000, f
    # the same worlds as the export's re-simulation (front.json says how many)
    r = cli("evaluate", str(full_run), "--solution", str(k), "--native", "--json",
            "--trials", str(js["worlds"]))
    assert r.returncode == 0, r.stderr[-2000:]
    res = json.loads(r.stdout)
    for key in ("duration_s", "fell", "distance_m", "reference_distance_m", "mean_correction_rad"):
        assert key in res
    row = df[df["solution"] == k].iloc[0]
    assert res["duration_s"] == pytest.approx(row["duration_s"])
    assert res["distance_m"] == pytest.approx(row["distance_m"])
    r = cli("evaluate", str(full_run), "--solution", "99", "--native")
    assert r.returncode == 2 and "the front has" in r.stderr


@pytest.mark.slow
def test_export_of_a_front_too_large_to_record_is_the_same(full_run, tmp_path, monkeypatch):
    """Past RECORD_LIMIT_BYTES export re-simulates only the chosen solutions:
    their tables and motions are the same bytes as when the front is recorded."""
    import shutil

    from gaitevo.analysis import export as E
    runs = {}
    for name, limit in (("recorded", E.RECORD_LIMIT_BYTES), ("again", 0)):
        run = tmp_path / name
        shutil.copytree(full_run, run, ignore=shutil.ignore_patterns("export", ".lock"))
        monkeypatch.setattr(E, "RECORD_LIMIT_BYTES", limit)
        runs[name] = E.export(run, video=False, log=lambda *_: None)
    names = sorted(p.name for p in runs["recorded"].glob("*") if p.suffix in
                   (".csv", ".amc", ".bvh", ".asf"))
    assert any(n.startswith("solution_") for n in names)
    assert names == sorted(p.name for p in runs["again"].glob("*") if p.suffix in
                           (".csv", ".amc", ".bvh", ".asf"))
    for n in names:
        assert (runs["recorded"] / n).read_bytes() == (runs["again"] / n).read_bytes(), n


def test_amc_export_matches_mujoco_kinematics(tmp_path):
    """ASF+AMC written for the robot, re-read by our parser: FK = MuJoCo's bodies."""
    import mujoco

    from gaitevo.mocap import amc_kinematics, read_amc, read_asf
    from gaitevo.robot import load_model, load_robot
    from gaitevo.analysis.motion_export import write_amc, write_asf
    m = load_model(load_robot())
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    Q = np.tile(m.qpos0, (3, 1))
    Q[:, :3] = rng.normal(size=(3, 3))
    quat = rng.normal(size=(3, 4))
    Q[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    Q[:, 7:] = rng.uniform(-0.4, 0.4, (3, m.nq - 7))
    write_asf(tmp_path / "r.asf", m)
    write_amc(tmp_path / "r.amc", m, Q, 1 / 120)  # already at 120 Hz: no resampling
    kin = amc_kinematics(read_amc(tmp_path / "r.amc", read_asf(tmp_path / "r.asf")))
    from gaitevo.mocap.kinematics import P_CMU_TO_ROBOT  # noqa: F401  (Z-up already applied)
    for t in range(3):
        d.qpos[:] = Q[t]
        mujoco.mj_kinematics(m, d)
        for joint, body in [("l_ankle_roll", "l_foot"), ("r_elbow", "r_forearm"),
                            ("neck_pitch", "head")]:
            np.testing.assert_allclose(kin.end[t, kin.names.index(joint)],
                                       d.xpos[m.body(body).id], atol=2e-5)


def test_cmu_config_names_its_capture_and_finds_it():
    from gaitevo.mocap.data import resolve_files
    from gaitevo.runner.config import load_config
    cfg = load_config(ROOT / "configs" / "qrio_cmu35.yaml")
    assert cfg.reference.files == ("cmu:35_01",)
    assert [p.resolve() for p in resolve_files(cfg.reference.files)] == [ASF.resolve(),
                                                                       AMC.resolve()]


@pytest.mark.parametrize("path", sorted((ROOT / "configs").glob("*.yaml")), ids=lambda p: p.name)
def test_every_shipped_config_validates(path):
    """Run configs load and sweep files expand into valid runs (a base config's
    new settings must not break the sweeps built on it)."""
    from gaitevo.runner.config import load_config
    from gaitevo.runner.sweep import expand
    if "base" in yaml.safe_load(path.read_text()):
        _, runs = expand(path)
        assert runs
    else:
        load_config(path)


def test_a_sweep_in_a_users_folder_starts_from_a_shipped_config_by_name(tmp_path, capsys):
    """``base: gpu`` in a sweep file far from the package: the shipped GPU recipe, its
    seeds one group (one batch); a base that is neither a file nor a shipped name is
    one line naming it, exit 2."""
    from gaitevo.cli import main
    from gaitevo.runner.sweep import expand, groups
    f = tmp_path / "seeds.yaml"
    f.write_text("base: gpu\nset: {time_limit_s: 300}\nzip: {seed: [0, 1, 2]}\n")
    name, runs = expand(f)
    assert name == "seeds" and [cfg.seed for _, cfg in runs] == [0, 1, 2]
    assert all(cfg.population == 512 and cfg.physics.impl == "warp" and cfg.walker_in_batch
               and cfg.time_limit_s == 300 for _, cfg in runs)
    assert len(list(groups(runs))) == 1
    f.write_text("base: gpu_typo\nzip: {seed: [0, 1]}\n")
    assert main(["sweep", str(f), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "gpu_typo" in err, err
    assert not (tmp_path / "out").exists()


def test_headless_gl_backend_only_if_its_library_loads(monkeypatch):
    """MUJOCO_GL=egl on a box without libEGL breaks `import mujoco` itself (the
    GPU machine has none), so ensure_gl sets only a backend whose library loads."""
    from gaitevo.viz import video
    monkeypatch.setattr(video.sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    for loadable, expected in [((), None), (("OSMesa",), "osmesa"), (("EGL", "OSMesa"), "egl")]:
        monkeypatch.delenv("MUJOCO_GL", raising=False)
        monkeypatch.setattr(video, "_loads", lambda name, ok=loadable: name in ok)
        video.ensure_gl()
        assert os.environ.get("MUJOCO_GL") == expected
    monkeypatch.setenv("MUJOCO_GL", "glfw")  # a user's choice is kept
    video.ensure_gl()
    assert os.environ["MUJOCO_GL"] == "glfw"


@pytest.mark.slow
def test_compiled_programs_are_kept_for_the_next_command(tmp_path):
    """Without JAX's own cache setting (here set empty), ``gaitevo run`` keeps its compiled programs in
    ``$XDG_CACHE_HOME/gaitevo/xla``; the next run loads them (JAX logs the hits) and
    ends on the same front bit for bit; ``GAITEVO_XLA_CACHE=0`` keeps none."""
    env = {"JAX_COMPILATION_CACHE_DIR": "", "XDG_CACHE_HOME": str(tmp_path / "cache")}

    def run(name, extra=None):
        r = cli("run", "smoke", "--out", str(tmp_path / name), "--quiet",
                "--set", "episode.perturb.sensor_noise=0.05", env=dict(env, **(extra or {})),
                timeout=300)
        assert r.returncode == 0, r.stderr[-2000:]
        return r.stderr

    run("first")
    assert any((tmp_path / "cache" / "gaitevo" / "xla").iterdir())
    log = run("second", {"JAX_DEBUG_LOG_MODULES": "jax._src.compiler"})
    assert "PERSISTENT COMPILATION CACHE HIT" in log.upper()
    for a, b in zip(front(tmp_path / "first"), front(tmp_path / "second")):
        np.testing.assert_array_equal(a, b)
    run("off", {"GAITEVO_XLA_CACHE": "0", "XDG_CACHE_HOME": str(tmp_path / "none")})
    assert not (tmp_path / "none").exists()

"""A newcomer's first hour: data by name, the package outside the repository, exports
that play right, the Python API of the README."""

import functools
import os
import re
import subprocess
import sys
import venv

import numpy as np
import pytest
from conftest import AMC, ASF, ROOT

from gaitevo.cli import main

pytestmark = pytest.mark.timeout(900)


def test_capture_names_resolve_from_gaitevo_data_then_cache(tmp_path, monkeypatch, capsys):
    from gaitevo.mocap.data import resolve_files
    data, cache = tmp_path / "data", tmp_path / "cache"
    (data / "subjects" / "35").mkdir(parents=True)
    (cache / "cmu").mkdir(parents=True)
    for d in (data / "subjects" / "35", cache / "cmu"):
        (d / "35.asf").write_bytes(ASF.read_bytes())
        (d / "35_01.amc").write_bytes(AMC.read_bytes())
    monkeypatch.setenv("GAITEVO_CACHE", str(cache))
    monkeypatch.setenv("GAITEVO_DATA", str(data))
    assert resolve_files(["cmu:35_01"])[0].parent == data / "subjects" / "35"
    monkeypatch.delenv("GAITEVO_DATA")
    assert resolve_files(["cmu:35_01"])[0].parent == cache / "cmu"
    # Unknown trial: one line saying how to get it and where to put it.
    assert main(["mocap", "import", "cmu:99_99", "-o", str(tmp_path / "o.npz")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "gaitevo mocap fetch 99_99" in err and str(cache) in err
    # A relative path on the command line is relative to the working folder; ~ expands.
    monkeypatch.chdir(tmp_path / "data" / "subjects")
    monkeypatch.setenv("HOME", str(tmp_path))
    assert main(["mocap", "import", "35/35.asf", "~/cache/cmu/35_01.amc", "-o",
                 str(tmp_path / "r.npz"), "--duration", "3"]) == 0
    assert (tmp_path / "r.npz").exists()


def test_fetch_offline_says_where_to_put_the_files(tmp_path, capsys):
    dest = tmp_path / "cache"
    rc = main(["mocap", "fetch", "35_01", "--dest", str(dest), "--base-url",
               "http://127.0.0.1:9", "--timeout", "5"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1
    assert "download subjects/35/35.asf and 35_01.amc" in err and str(dest) in err
    assert not dest.exists()  # no empty folder left


def test_cli_version_help_and_config_list(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and re.match(r"gaitevo \d+\.\d+", capsys.readouterr().out)
    for cmd in (["run"], ["export"], ["evaluate"], ["mocap", "import"], ["sweep"], ["resume"]):
        with pytest.raises(SystemExit):
            main([*cmd, "--help"])
        text = capsys.readouterr().out
        flat = " ".join(text.split())
        assert "examples:" in text, cmd
        assert "(default: None)" not in flat and not re.search(
            r"default[^()]*\) \(default:", flat), cmd  # each default said once
    assert main(["config", "list"]) == 0
    listed = capsys.readouterr().out
    assert "default" in listed and "qrio_cmu35" in listed and "smoke" in listed
    runs, sweeps = listed.split("sweep files")
    assert "sweep_example" in sweeps and "sweep_example" not in runs
    with pytest.raises(SystemExit) as e:
        main(["run", "default", "--bogus"])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and len(err.splitlines()) == 1 and "--bogus" in err


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The wheel built and installed in a fresh venv (its dependencies from this
    environment): ``(python, env, site, home)``, to run from a folder far from the repo."""
    tmp = tmp_path_factory.mktemp("wheel")
    wheels = tmp / "wheels"
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                        str(wheels), str(ROOT)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    wheel = next(wheels.glob("gaitevo-*.whl"))
    env_dir = tmp / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    py = env_dir / "bin" / "python"
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()"
                           "['purelib'])"], capture_output=True, text=True).stdout.strip()
    import sysconfig
    with open(os.path.join(site, "deps.pth"), "w") as f:  # the dependencies, not gaitevo
        f.write(sysconfig.get_paths()["purelib"] + "\n")
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                        site, str(wheel)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "GAITEVO_DATA")}
    env["HOME"] = str(tmp)
    return py, env, site, tmp


def test_wheel_installs_and_runs_by_name_outside_the_repository(installed, tmp_path):
    """Build the wheel, install it in a fresh venv, and run a shipped config by name in a
    folder far from the repo."""
    py, env, site, _ = installed
    work = tmp_path / "elsewhere"
    work.mkdir()
    gaitevo = [str(py), "-m", "gaitevo"]
    r = subprocess.run([*gaitevo, "run", "smoke", "--quiet"], cwd=work, capture_output=True,
                       text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    assert (work / "runs" / "smoke" / "front.npz").exists()  # outputs in the working folder
    r = subprocess.run([*gaitevo, "run", "smoke", "--quiet"], cwd=work, capture_output=True,
                       text=True, timeout=600, env=env)
    assert r.returncode == 0 and (work / "runs" / "smoke-2" / "front.npz").exists()  # numbered
    loc = subprocess.run([str(py), "-c", "import gaitevo; print(gaitevo.__file__)"], cwd=work,
                         capture_output=True, text=True, env=env).stdout
    assert str(ROOT) not in loc and site in loc
    r = subprocess.run([*gaitevo, "config", "show", "default"], cwd=work, capture_output=True,
                       text=True, env=env)
    assert r.returncode == 0 and "name: default" in r.stdout


@pytest.mark.slow
def test_a_newcomers_path_from_the_wheel(installed, tmp_path):
    """The README's path, from the installed wheel in a folder far from the repo: the quick
    job, ``gaitevo runs``, ``gaitevo evaluate RUN`` (its chosen walker, its own world), and
    the report page read by headless Chromium (where it is installed)."""
    import json
    import shutil
    py, env, _, _ = installed
    work = tmp_path / "newcomer"
    work.mkdir()
    gaitevo = [str(py), "-m", "gaitevo"]

    def run(*args, timeout=800):
        r = subprocess.run([*gaitevo, *args], cwd=work, capture_output=True, text=True,
                           timeout=timeout, env=env)
        assert r.returncode == 0, r.stderr[-3000:]
        return r

    r = run("run", "nominal")
    assert "a walker of the whole episode" in r.stdout and "human-likeness" in r.stdout
    listed = run("runs").stdout
    assert "runs/nominal" in listed and "walker" in listed.splitlines()[1]
    ev = json.loads(run("evaluate", "runs/nominal", "--json").stdout)
    assert ev["world"] == "own" and not ev["fell"] and ev["human_likeness"] > 0
    page = work / "runs" / "nominal" / "export" / "report.html"
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("no chromium for the report page (apt-get install chromium); the rest ran")
    r = subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu",
                        "--virtual-time-budget=10000", "--dump-dom", page.as_uri()],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and 'data-loaded="yes"' in r.stdout
    sections = dict(re.findall(r'<section id="([^"]+)" data-rendered="(\w+)"', r.stdout))
    for s in ("summary", "front", "video", "robustness", "similarity"):
        assert sections.get(s) == "yes", (s, sections)
    assert "Human-likeness" in r.stdout


def test_export_plays_at_real_time_and_bvh_reads_back_in_bvhio(tmp_path):
    """Video: as many seconds as the walk it shows (within a frame). BVH: bvhio, the
    test oracle, reads the exported motion back with the bodies where MuJoCo put them."""
    import imageio.v2 as imageio
    import mujoco

    from gaitevo.analysis.motion_export import write_bvh
    from gaitevo.robot import load_model, load_robot
    out = tmp_path / "run"
    assert main(["run", "smoke", "--out", str(out), "--quiet"]) == 0
    assert main(["export", str(out), "--robustness-trials", "2"]) == 0  # 50: test_default_run
    ex = out / "export"
    import json
    rows = json.loads((ex / "front.json").read_text())
    assert {"generation", "config", "units", "episode_s"} <= set(rows)
    k = sorted(int(p.stem.split("_")[1]) for p in ex.glob("video_*.mp4"))[0]
    walked = rows["solutions"][k]["duration_s"]
    reader = imageio.get_reader(ex / f"video_{k}.mp4")
    meta = reader.get_meta_data()
    n = reader.count_frames()
    assert abs(n / meta["fps"] - walked) <= 1 / meta["fps"] + 1e-6, (n, meta["fps"], walked)
    # BVH round trip, on a motion with every joint moving.
    bvhio = pytest.importorskip("bvhio")
    m = load_model(load_robot())
    rng = np.random.default_rng(0)
    Q = np.tile(m.qpos0, (4, 1))
    Q[:, :3] = rng.normal(size=(4, 3)) * 0.2
    q = rng.normal(size=(4, 4))
    Q[:, 3:7] = q / np.linalg.norm(q, axis=1, keepdims=True)
    Q[:, 7:] = rng.uniform(-0.5, 0.5, (4, m.nq - 7))
    write_bvh(tmp_path / "m.bvh", m, Q, 0.02)
    root = bvhio.readAsHierarchy(str(tmp_path / "m.bvh"))
    d = mujoco.MjData(m)
    from gaitevo.mocap.kinematics import P_CMU_TO_ROBOT as P
    for t in range(4):
        root.loadPose(t)
        d.qpos[:] = Q[t]
        mujoco.mj_kinematics(m, d)
        for body in ("l_foot", "r_forearm", "head", "torso"):
            j = root.filter(body)[0]
            np.testing.assert_allclose(P @ np.array(j.PositionWorld), d.xpos[m.body(body).id],
                                       atol=1e-4)


@pytest.mark.slow
def test_readme_api_example_runs(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    assert len(code.strip().splitlines()) <= 10
    monkeypatch.chdir(ROOT)
    code = code.replace('"walker.mp4"', repr(str(tmp_path / "walker.mp4")))
    # Its robustness table on 10 worlds a kind, not 50 (test_results re-simulates
    # the committed 50-world tables).
    from gaitevo.analysis.result import RunResult
    monkeypatch.setattr(RunResult, "robustness",
                        functools.partialmethod(RunResult.robustness, trials=10))
    exec(compile(code, "README.md", "exec"), {})
    assert (tmp_path / "walker.mp4").stat().st_size > 10_000

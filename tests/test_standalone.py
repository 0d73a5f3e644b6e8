"""The standalone controller: controller.json + robot.mjb + play_controller.py, without gaitevo.

The committed robust walker (``results/qrio_default``) is written out as a
standalone controller; the player runs in a fresh virtual environment that
has mujoco and numpy (and mujoco's own dependencies) and no gaitevo, and must
reproduce gaitevo's native re-simulation of that walker in the robot's own
world: the time walked, the distance, the heading and every qpos value of
every control step, to float64 round-off.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
RUN = ROOT / "results" / "qrio_default"


def _dists(*names) -> set:
    """``names`` and every distribution they require (with the extras asked
    for), installed here."""
    from importlib import metadata
    from packaging.requirements import Requirement
    seen, todo = set(), [(n, ()) for n in names]
    while todo:
        n, extras = todo.pop()
        try:
            d = metadata.distribution(n)
        except metadata.PackageNotFoundError:
            continue
        key = (d.metadata["Name"].lower(), tuple(sorted(extras)))
        if key in seen:
            continue
        seen.add(key)
        for r in d.requires or ():
            req = Requirement(r)
            if req.marker is None or any(req.marker.evaluate({"extra": e})
                                         for e in ("", *extras)):
                todo.append((req.name, tuple(req.extras)))
    return {n for n, _ in seen}


def _clean_venv(where: Path) -> Path:
    """A venv with no gaitevo: only mujoco, numpy and what they require,
    linked from this environment's site-packages."""
    from importlib import metadata
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(where)], check=True)
    links = where / "links"
    links.mkdir()
    for name in _dists("mujoco", "numpy"):
        d = metadata.distribution(name)
        for top in {f.parts[0] for f in d.files or ()}:
            src = Path(d.locate_file(top))
            if src.exists() and not (links / top).exists() and top != "..":
                (links / top).symlink_to(src)
    assert not (links / "gaitevo").exists()
    site = next((where / "lib").glob("python*/site-packages"))
    (site / "deps.pth").write_text(str(links) + "\n")
    return where / "bin" / "python"


@pytest.mark.timeout(300)
def test_player_reproduces_gaitevo_without_gaitevo(tmp_path):
    from gaitevo.runner.build import open_run
    from gaitevo.analysis.standalone import controller_dict, write_controller
    files = open_run(RUN)
    out = tmp_path / "controller"
    out.mkdir()
    c = write_controller(out, files, 0)
    assert sorted(p.name for p in out.iterdir()) == ["controller.json", "play_controller.py",
                                                     "robot.mjb"]
    assert len((out / "play_controller.py").read_text().splitlines()) <= 160
    on_disk = json.loads((out / "controller.json").read_text())
    assert on_disk["corrected_joints"] and len(on_disk["q_ref"]) == 1000
    assert on_disk["network"]["sizes"] == [12, 8]  # the velocity input; eight corrected joints

    py = _clean_venv(tmp_path / "venv")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    no = subprocess.run([str(py), "-c", "import gaitevo"], capture_output=True, env=env,
                        cwd=tmp_path)
    assert no.returncode != 0 and b"No module named 'gaitevo'" in no.stderr
    r = subprocess.run([str(py), str(out / "play_controller.py"), str(out / "controller.json"),
                        "--qpos", str(tmp_path / "q.npy")], capture_output=True, text=True,
                       env=env, cwd=tmp_path, timeout=240)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("walked 20.00 s (did not fall)")

    _, res = controller_dict(files, 0)
    _, gaitevo_q = res.recorder.motion(0)
    q = np.load(tmp_path / "q.npy")
    assert q.shape == gaitevo_q.shape == (1000, res.problem.model.nq)
    np.testing.assert_allclose(q, gaitevo_q, rtol=0, atol=1e-9)
    e = c["expected"]
    assert abs(e["walked_s"] - 20.0) < 1e-6 and e["distance_m"] > 5.0
    x0 = on_disk["qpos0"][on_disk["root_qpos"]]
    assert abs((q[-1, on_disk["root_qpos"]] - x0) - e["distance_m"]) < 1e-9


@pytest.mark.parametrize("guard", ["fall", "course", "phase_rate", "phase_velocity",
                                   "symmetric"])
def test_player_stops_at_the_fall_where_gaitevo_does(tmp_path, guard):
    """A controller that falls (the front's least-modified end, in a shorter
    reference), a walker held to a course it leaves (heading within 5 deg,
    10 cm sideways), and the walker given a gait-phase rate output (a seventh
    output column, ``controller.phase_rate: 0.3``): the player's time walked and
    every pose are gaitevo's."""
    import dataclasses
    from gaitevo.runner.build import open_run
    from gaitevo.analysis.standalone import controller_dict, write_controller
    sys.path.insert(0, str(ROOT / "gaitevo" / "analysis"))
    import play_controller as P
    files = open_run(RUN)
    k = int(np.argmax(files.F[:, 0]))  # the shortest walk of the front
    if guard == "course":
        k = int(np.argmin(files.F[:, 0]))  # a 20 s walker, which drifts off the line
        e = files.cfg.episode
        fall = dataclasses.replace(e.fall, max_heading_rad=0.087, max_drift_m=0.1)
        files = dataclasses.replace(files, cfg=dataclasses.replace(
            files.cfg, episode=dataclasses.replace(e, fall=fall)))
    if guard == "phase_rate":
        k = int(np.argmin(files.F[:, 0]))
        files = _with_phase_rate(_plain(files), 0.3)
        (tmp_path / "no_rate").mkdir()
    if guard == "phase_velocity":
        k = int(np.argmin(files.F[:, 0]))
        files = _with_phase_velocity(_plain(files))
    if guard == "symmetric":  # the committed walker's own controller
        k = int(np.argmin(files.F[:, 0]))
        assert files.cfg.controller.symmetric and files.X.shape[1] == 52
    write_controller(tmp_path, files, k)
    c, model = P.load(str(tmp_path / "controller.json"))
    rows = []
    r = P.play(c, model, on_step=lambda t, d, q: rows.append(q.copy()))
    _, res = controller_dict(files, k)
    row = res.row(0)
    assert r["fell"] == row["fell"] and (r["fell"] or guard.startswith("phase")
                                         or guard == "symmetric")
    if guard == "symmetric":
        assert not r["fell"]
    assert abs(r["walked_s"] - row["duration_s"]) < 1e-6
    assert abs(r["distance_m"] - row["distance_m"]) < 1e-9
    assert abs(r["heading_deg"] - row["heading_deg"]) < 1e-6  # the last stride's, or the end's
    np.testing.assert_allclose(np.array(rows), res.recorder.motion(0)[1], rtol=0, atol=1e-9)
    if guard == "phase_rate":  # the rate output changes the walk
        assert c["network"]["sizes"][-1] == len(files.cfg.controller.joints) + 1
        assert c["network"]["phase_rate"] == 0.3
        assert len(c["q_ref"]) > len(c["pace_x"]) == 1000
        write_controller(tmp_path / "no_rate", open_run(RUN), k)
        c0, _ = P.load(str(tmp_path / "no_rate" / "controller.json"))
        r0 = P.play(c0, model)
        assert r0["walked_s"] != r["walked_s"] or abs(r0["distance_m"] - r["distance_m"]) > 1e-3
    if guard == "phase_velocity":  # four more inputs, and they change the walk
        assert c["network"]["sizes"][0] == 16 and c["observation"]["phase_velocity"]
        (tmp_path / "plain").mkdir()
        write_controller(tmp_path / "plain", open_run(RUN), k)
        r0 = P.play(*P.load(str(tmp_path / "plain" / "controller.json")))
        assert r0["walked_s"] != r["walked_s"] or abs(r0["distance_m"] - r["distance_m"]) > 1e-3
    if guard == "symmetric":  # written out as the plain network it expands to
        assert c["network"]["symmetric"] and c["network"]["sizes"] == [12, 8]
        W = np.asarray(c["layers"][0][0])
        assert np.array_equal(W[:, 4], -W[[0, 1, 2, 3, 4, 6, 5, 7, 8, 9, 10, 11], 0]
                              * [-1, 1, -1, 1, -1, 1, 1, -1, -1, -1, 1, -1])
    if guard == "course":  # the 20 s walker left the course: turned or sideways
        assert r["walked_s"] < 19.0
        assert abs(r["heading_deg"]) > 5.0 or abs(r["lateral_m"]) > 0.1


def _with_phase_velocity(files):
    """``files`` with ``controller.phase_velocity`` on and every solution's input
    layer given four more rows (the phase-gated velocities; fixed random weights)."""
    import dataclasses
    n_out = len(files.cfg.controller.joints)
    n_in = (files.X.shape[1] - n_out) // n_out
    extra = 0.3 * np.random.default_rng(1).normal(size=(4, n_out))
    X = [np.concatenate([np.vstack([x[:n_in * n_out].reshape(n_in, n_out), extra]).ravel(),
                         x[n_in * n_out:]]) for x in np.asarray(files.X, np.float64)]
    cfg = files.cfg
    cfg = dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller,
                                                                  phase_velocity=True))
    return dataclasses.replace(files, X=np.asarray(X, np.float32), cfg=cfg)


def _with_phase_rate(files, rate: float):
    """``files`` with ``controller.phase_rate`` on and every solution's output layer
    given a seventh column (the rate; fixed random weights, bias 0.1), and the
    longer reference such a run builds."""
    import dataclasses
    cfg = files.cfg
    n_out = len(cfg.controller.joints)
    n_in = (files.X.shape[1] - n_out) // n_out  # the single-layer network's inputs
    rng = np.random.default_rng(0)
    extra_w = 0.3 * rng.normal(size=(n_in, 1))
    X = []
    for x in np.asarray(files.X, np.float64):
        W, b = x[:n_in * n_out].reshape(n_in, n_out), x[n_in * n_out:]
        X.append(np.concatenate([np.hstack([W, extra_w]).ravel(), b, [0.1]]))
    from gaitevo.runner.build import load_robot_of, make_reference
    cfg = dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller,
                                                                  phase_rate=rate))
    ref = make_reference(cfg, load_robot_of(cfg))  # the built-in gait, 26 s for the faster gait
    np.testing.assert_array_equal(ref.arrays.q[:1000], files.ref.arrays.q)
    return dataclasses.replace(files, X=np.asarray(X, np.float32), cfg=cfg, ref=ref)



def _plain(files):
    """``files`` with its symmetric controllers written as the plain networks they expand
    to (``controller.symmetric`` off, 104 weights each): the same controllers."""
    import dataclasses
    from gaitevo.policy.symmetry import expand
    from gaitevo.runner.build import make_problem_from
    pb = make_problem_from(files.cfg, files.ref, "native")
    assert pb.expansion is not None
    cfg = files.cfg
    cfg = dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller,
                                                                  symmetric=False))
    X = expand(np, pb.expansion, np.asarray(files.X, np.float32))
    return dataclasses.replace(files, X=X, cfg=cfg)

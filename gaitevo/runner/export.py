"""``gaitevo export`` and ``gaitevo evaluate``: read a run directory, re-simulate, write results.

Export writes ``RUN_DIR/export/``:

* ``front.csv`` / ``front.json`` / ``front.npz``: one row per front solution,
  objectives in their own sense and unit plus diagnostics (duration in s,
  fell, distance, reference distance, mean correction, energy) from a native
  MuJoCo re-simulation; ``front.npz`` also holds the weights.
* per chosen solution ``K``: ``joints_K.csv`` (time, reference and achieved
  joint angles), ``solution_K.amc`` with ``robot.asf`` (CMU-viewer playable),
  ``joints_K.png`` and ``video_K.mp4``.
* ``front.png``, ``hypervolume.png``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import sys
from pathlib import Path

import jax
import numpy as np

from gaitevo.errors import GaitevoError
from gaitevo.objectives import REGISTRY, natural_values
from gaitevo.reference import load_reference
from gaitevo.rollout import make_evaluator, pick_backend
from gaitevo.rollout.native_backend import NativeRunner
from gaitevo.runner.config import load_config
from gaitevo.runner.run import make_problem_from

EVAL_KEY = 2**20


@dataclasses.dataclass
class RunFiles:
    run_dir: Path
    cfg: object
    ref: object
    X: np.ndarray
    F: np.ndarray


def open_run(run_dir) -> RunFiles:
    run_dir = Path(run_dir)
    for f in ("config.yaml", "reference.npz", "front.npz"):
        if not (run_dir / f).exists():
            raise GaitevoError(f"not a finished gaitevo run (no {f})", run_dir)
    cfg = load_config(run_dir / "config.yaml")
    ref = load_reference(run_dir / "reference.npz")
    try:
        with np.load(run_dir / "front.npz") as z:
            X, F = z["X"], z["F"]
    except Exception as e:  # noqa: BLE001
        raise GaitevoError(f"front.npz unreadable ({type(e).__name__})", run_dir) from None
    return RunFiles(run_dir, cfg, ref, X, F)


def perturbed_config(cfg, perturb: dict):
    """Episode changes for ``--perturb push=N,noise=S,friction=F,mass=M,init=R``."""
    e = cfg.episode
    changes = {}
    for k, v in perturb.items():
        if k == "push":
            changes["push_n"] = float(v)
        elif k == "noise":
            changes["sensor_noise"] = float(v)
        elif k == "friction":
            changes["friction_range"] = (float(v), float(v))
        elif k == "mass":
            changes["mass_range"] = (float(v), float(v))
        elif k == "init":
            changes["init_noise_rad"] = float(v)
        else:
            raise GaitevoError(f"--perturb: unknown key {k!r} (push, noise, friction, mass, init)")
    return dataclasses.replace(cfg, episode=dataclasses.replace(e, **changes))


def parse_perturb(text: str | None) -> dict:
    out = {}
    for item in filter(None, (text or "").split(",")):
        if "=" not in item:
            raise GaitevoError(f"--perturb: expected key=value, got {item!r}")
        k, v = item.split("=", 1)
        try:
            float(v)
        except ValueError:
            raise GaitevoError(f"--perturb {k}: {v!r} is not a number") from None
        out[k.strip()] = v
    return out


def simulate(cfg, ref, params: np.ndarray, seed: int = 0, record: bool = False,
             render: bool = False, fps: int = 30):
    """Native re-simulation of ``params[n, P]``: stats, and for row 0 the
    trajectory (``qpos[T, nq]``) and video frames when asked."""
    pb = make_problem_from(cfg, ref)
    runner = NativeRunner(pb, len(params))
    traj, frames = [], []
    renderer = None
    if render:
        import mujoco

        try:
            renderer = mujoco.Renderer(pb.model, 360, 480)
        except Exception as e:  # no OpenGL here: keep the tables, plots and AMC
            print(f"gaitevo: warning: no video ({type(e).__name__}: {str(e).splitlines()[0]}; "
                  "try MUJOCO_GL=egl or osmesa)", file=sys.stderr)
            renderer = None
        every = max(1, int(round(1.0 / (fps * pb.dt))))
        data = None

    def on_step(t, r, alive):
        nonlocal data
        if record:
            traj.append(r.qpos[0].copy())
        if renderer is not None and t % every == 0:
            data = r.batch.get_data(0, data)
            import mujoco
            mujoco.mj_forward(pb.model, data)
            renderer.update_scene(data, camera="track")
            frames.append(renderer.render().copy())

    st = runner.run(np.asarray(params), seed=seed,
                    on_step=on_step if (record or render) else None)
    if renderer is not None:
        renderer.close()
    return pb, st, np.array(traj), frames


def front_rows(files: RunFiles, native: bool = True):
    """Objectives and diagnostics of every front solution (re-simulated)."""
    cfg = files.cfg
    pb = make_problem_from(cfg, files.ref)
    ev = make_evaluator(pb, cfg.objectives, "native" if native else pick_backend("auto"),
                        cfg.microbatch)
    F, diag = ev(files.X, jax.random.fold_in(jax.random.key(cfg.seed), EVAL_KEY))
    rows = []
    vals = natural_values(F, cfg.objectives)
    for k in range(len(files.X)):
        row = {"solution": k}
        for j, name in enumerate(cfg.objectives):
            row[name] = float(vals[k, j])
        row.update({"duration_s": float(diag["duration_s"][k]), "fell": bool(diag["fell"][k]),
                    "distance_m": float(diag["distance_m"][k]),
                    "reference_distance_m": float(pb.context.reference_distance_m),
                    "mean_correction_rad": float(diag["mean_correction_rad"][k]),
                    "energy_j": float(diag["energy_j"][k])})
        rows.append(row)
    return rows, F


def choose(rows) -> list[int]:
    """The best walker (longest, then least correction) and the least-modified one."""
    best = max(rows, key=lambda r: (r["duration_s"], -r["mean_correction_rad"]))["solution"]
    least = min(rows, key=lambda r: r["mean_correction_rad"])["solution"]
    return sorted({best, least})


def export(run_dir, solutions=None, video: bool = True, log=print) -> Path:
    from gaitevo.runner.amc_export import write_amc, write_asf
    from gaitevo.viz.plots import plot_curve, plot_front, plot_joint_curves
    files = open_run(run_dir)
    cfg = files.cfg
    out = files.run_dir / "export"
    out.mkdir(exist_ok=True)
    rows, F = front_rows(files)
    with open(out / "front.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (out / "front.json").write_text(json.dumps({"objectives": list(cfg.objectives),
                                                "solutions": rows}, indent=1))
    np.savez(out / "front.npz", X=files.X, F=files.F,
             **{k: np.array([r[k] for r in rows]) for k in rows[0]})
    labels = [f"{n} ({REGISTRY[n].unit})" for n in cfg.objectives]
    vals = np.array([[r[n] for n in cfg.objectives] for r in rows])
    if vals.shape[1] >= 2:
        # The front as the run scored it; where native MuJoCo disagrees (a run
        # on MJX), its re-simulation of each point too.
        run_vals = natural_values(files.F, cfg.objectives)
        others = ({} if np.allclose(run_vals, vals, atol=1e-6)
                  else {"native re-simulation": vals[:, :2]})
        plot_front(out / "front.png", run_vals[:, :2], labels[:2], others=others,
                   title=f"{cfg.name}: Pareto front", front_label="Pareto front (the run)")
    metrics = [json.loads(line) for line in (files.run_dir / "metrics.jsonl").read_text().splitlines()]
    g = [m["generation"] for m in metrics]
    plot_curve(out / "hypervolume.png", g, {"hypervolume": [m["hypervolume"] for m in metrics]},
               "generation", "hypervolume", title=cfg.name)
    chosen = choose(rows) if solutions is None else list(solutions)
    for k in chosen:
        if not 0 <= k < len(files.X):
            raise GaitevoError(f"--solution {k}: the front has {len(files.X)} solutions")
    pb = None
    for k in chosen:
        pb, st, traj, frames = simulate(cfg, files.ref, files.X[k:k + 1],
                                        seed=0, record=True, render=video)
        T = len(traj)
        t = (np.arange(T) + 1) * pb.dt
        q = traj[:, pb.layout.qpos_joint]
        qref = files.ref.arrays.q[:T]
        with open(out / f"joints_{k}.csv", "w", newline="") as f:
            w = csv.writer(f)
            names = files.ref.joint_names
            w.writerow(["time_s"] + [f"ref_{n}" for n in names] + [f"achieved_{n}" for n in names])
            for i in range(T):
                w.writerow([f"{t[i]:.4f}"] + [f"{v:.6f}" for v in qref[i]] + [f"{v:.6f}" for v in q[i]])
        write_amc(out / f"solution_{k}.amc", pb.model, traj)
        plot_joint_curves(out / f"joints_{k}.png", t, files.ref.joint_names,
                          {"reference": qref, "achieved": q},
                          title=f"solution {k}: walked {rows[k]['duration_s']:.2f} s",
                          max_seconds=3.0)
        if video and frames:
            from gaitevo.viz.video import write_video
            write_video(out / f"video_{k}.mp4", frames)
    if pb is not None:
        write_asf(out / "robot.asf", pb.model, cfg.robot)
    log(f"wrote {out}: front of {len(rows)}, solutions {chosen}")
    return out


def evaluate(run_dir, solution: int, native: bool = False, perturb: dict | None = None,
             trials: int = 1, seed: int = 0) -> dict:
    files = open_run(run_dir)
    if not 0 <= solution < len(files.X):
        raise GaitevoError(f"--solution {solution}: the front has {len(files.X)} solutions")
    cfg = perturbed_config(files.cfg, perturb or {})
    pb = make_problem_from(cfg, files.ref)
    # Without --native: MJX where there is a GPU, else native MuJoCo anyway.
    ev = make_evaluator(pb, cfg.objectives, "native" if native else pick_backend("auto"),
                        cfg.microbatch)
    # Trials are copies of the solution; each gets its own key (noise, pushes,
    # randomised friction and masses differ), the deterministic parts are equal.
    X = np.repeat(files.X[solution:solution + 1], trials, axis=0)
    key = jax.random.fold_in(jax.random.key(cfg.seed + seed), EVAL_KEY)
    F, d = ev(X, key)
    walked = ~d["fell"].astype(bool)
    out = {"solution": solution, "backend": ev.backend, "trials": trials,
           "duration_s": float(d["duration_s"].mean()), "fell": bool(d["fell"][0]),
           "distance_m": float(d["distance_m"].mean()),
           "reference_distance_m": float(pb.context.reference_distance_m),
           "mean_correction_rad": float(d["mean_correction_rad"].mean()),
           "episode_s": float(pb.n_steps * pb.dt), "walk_share": float(walked.mean()),
           "perturb": {k: float(v) for k, v in (perturb or {}).items()}}
    return out


def cmd_export(a) -> int:
    export(a.run_dir, solutions=a.solution, video=not a.no_video)
    return 0


def cmd_evaluate(a) -> int:
    res = evaluate(a.run_dir, a.solution, native=a.native, perturb=parse_perturb(a.perturb),
                   trials=a.trials)
    if a.json:
        print(json.dumps(res))
    else:
        if res["trials"] > 1:
            state = f"mean of {res['trials']} trials"
        else:
            state = "fell" if res["fell"] else "walked the whole episode"
        print(f"solution {res['solution']} ({res['backend']}): {state}: "
              f"{res['duration_s']:.2f} of {res['episode_s']:.2f} s, "
              f"{res['distance_m']:.2f} m of the reference's {res['reference_distance_m']:.2f} m, "
              f"mean correction {res['mean_correction_rad']:.4f} rad"
              + (f", {100 * res['walk_share']:.0f}% of {res['trials']} trials walked"
                 if res["trials"] > 1 else ""))
    return 0


def add_export_commands(sub) -> None:
    e = sub.add_parser("export", help="write front tables, plots, AMC and videos of a run")
    e.add_argument("run_dir")
    e.add_argument("--solution", type=int, action="append", help="solution index (repeatable)")
    e.add_argument("--no-video", action="store_true")
    e.set_defaults(func=cmd_export)
    v = sub.add_parser("evaluate", help="re-simulate one front solution")
    v.add_argument("run_dir")
    v.add_argument("--solution", type=int, required=True, help="index into the front")
    v.add_argument("--native", action="store_true", help="native MuJoCo instead of MJX")
    v.add_argument("--perturb", help="push=N,noise=S,friction=F,mass=M,init=RAD")
    v.add_argument("--trials", type=int, default=1, help="independent trials (robustness)")
    v.add_argument("--json", action="store_true", help="print one JSON object")
    v.set_defaults(func=cmd_evaluate)

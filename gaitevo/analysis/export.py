"""``gaitevo export``: a run's front as tables, plots, motions and videos.

Export writes ``RUN_DIR/export/`` (into a temporary folder first, renamed when
complete, so a failed export leaves the previous one intact), and refuses a
run that a live process still holds:

* ``front.csv`` / ``front.json`` / ``front.npz``: one row per front solution,
  every column with its unit: what the run scored (``run_*``) and a native
  MuJoCo re-simulation in the run's episode settings (walking time, fell,
  distance, heading, sideways drift, mean correction, energy, share of trials
  walked). ``front.json`` also holds the generation and the resolved config;
  ``front.npz`` the weights.
* per chosen solution ``K``: ``joints_K.csv`` (time, reference and achieved
  joint angles in rad), ``solution_K.amc`` with ``robot.asf`` (120 Hz, CMU
  viewers), ``solution_K.bvh`` (Blender, bvhio), ``joints_K.png`` and
  ``video_K.mp4`` at real time.
* ``front.png``, ``hypervolume.png``.
* ``robustness.json`` / ``robustness.png``: the best walker's share of
  perturbed worlds walked, per kind and all at once, and where it fell
  (:mod:`gaitevo.analysis.robustness`).
* ``similarity.json`` / ``similarity.png``: the best walker's gait against the
  human capture's (:mod:`gaitevo.analysis.similarity`).
* ``report.html``: all of it in one self-contained page (:mod:`gaitevo.viz.report`).
* ``controller.json``, ``robot.mjb``, ``play_controller.py``: the best walker
  (or ``--controller K``) as a standalone controller, with a player that needs
  only ``mujoco`` and ``numpy`` (:mod:`gaitevo.analysis.standalone`).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import shutil
import sys
from pathlib import Path

import numpy as np

from gaitevo.errors import GaitevoError
from gaitevo.objectives import REGISTRY, natural_values
from gaitevo.rollout.perturb import is_neutral
from gaitevo.runner.build import RunFiles, checked_walker, open_run, resimulate
from gaitevo.runner.checkpoint import is_locked
from gaitevo.runner.config import to_dict
from gaitevo.analysis.robustness import DEFAULT_TRIALS, robustness, table
from gaitevo.analysis.robustness import write as write_robustness

UNITS = {"s": "s", "m": "m", "rad": "rad", "deg": "deg", "j": "J", "w": "W"}
VIDEO_FPS = 25  # frames every 0.04 s at a 50 Hz control rate: written at the real rate


def render_motion(pb, qpos, fps: int = VIDEO_FPS, human: bool = True):
    """Video frames of ``qpos[T, nq]`` (one per control step) at about ``fps``
    (an iterator, rendered as consumed), and the simulated time between them
    (s): ``([], 0.0)`` without OpenGL. ``human``: the human's walk on the
    robot's body beside it, on the same clock (translucent;
    :func:`gaitevo.analysis.ghost.ghost_qpos`)."""
    every = max(1, int(round(1.0 / (fps * pb.dt))))
    try:
        from gaitevo.analysis.ghost import ghost_qpos
        from gaitevo.viz.video import render_qpos
        ghost = ghost_qpos(pb, qpos) if human else None
        return render_qpos(pb.model, qpos[::every], camera="track",
                           ghost=None if ghost is None else ghost[::every]), every * pb.dt
    except Exception as e:  # noqa: BLE001 - no OpenGL here: keep the tables, plots and motions
        print(f"gaitevo: warning: no video ({type(e).__name__}: {str(e).splitlines()[0]}; "
              "try MUJOCO_GL=egl or osmesa)", file=sys.stderr)
        return [], 0.0


RECORD_LIMIT_BYTES = 256 * 2**20  # front_rows records every solution's motion up to this size
FRONT_WORLDS = 16  # a randomised run's front is re-simulated in at least this many worlds


def front_rows(files: RunFiles, record: bool = False):
    """The run's scores and a native re-simulation of every front solution:
    ``(rows, resim)`` (:class:`~gaitevo.runner.build.Resim`; with ``record``
    its recorder holds every solution's motion in its first evaluation world,
    within the size limit). ``on_front``: whether the re-simulated objectives
    of no other solution dominate the solution's own. A run evolved in
    randomised worlds is re-simulated in at least :data:`FRONT_WORLDS` of them,
    so its best walker is chosen on more than its few training worlds."""
    cfg, e = files.cfg, files.cfg.episode
    if not is_neutral(e.perturb) and e.trials < FRONT_WORLDS:
        cfg = dataclasses.replace(cfg, episode=dataclasses.replace(e, trials=FRONT_WORLDS))
    res = resimulate(cfg, files.ref, files.X, "native", record=record,
                     record_limit_bytes=RECORD_LIMIT_BYTES)
    pb = res.problem
    run_vals = natural_values(files.F, cfg.objectives)
    front = non_dominated(res.F)
    rows = []
    for k in range(len(files.X)):
        row = {"solution": k}
        for j, name in enumerate(cfg.objectives):
            o = REGISTRY[name]
            v = float(run_vals[k, j])
            if name == "duration":
                row["run_walking_time_s"] = v * pb.episode_s
            else:
                row[f"run_{name}_{o.unit if o.unit != '1' else 'ratio'}"] = v
        row.update(res.row(k))
        row["on_front"] = bool(front[k])
        rows.append(row)
    return rows, res


def non_dominated(F) -> np.ndarray:
    """``bool[N]``: rows of ``F[N, M]`` (minimised) that no other row dominates."""
    F = np.asarray(F, np.float64)
    le = np.all(F[:, None, :] <= F[None, :, :], axis=-1)
    lt = np.any(F[:, None, :] < F[None, :, :], axis=-1)
    return ~np.any(le & lt, axis=0)


def best_walker(rows) -> int:
    """The re-simulated front's best walker: the largest share of worlds
    walked for the whole episode, then the longest mean walk, then farthest,
    then least correction."""
    return max(rows, key=lambda r: (r["walk_share"], r["duration_s"], r["distance_m"],
                                    -r["mean_correction_rad"]))["solution"]


def choose(rows, best: int | None = None) -> list[int]:
    """The best walker (``best``, or :func:`best_walker`) and the least-modified solution."""
    least = min(rows, key=lambda r: r["mean_correction_rad"])["solution"]
    return sorted({best_walker(rows) if best is None else best, least})


def _tables(out: Path, files: RunFiles, rows: list[dict], worlds: int) -> None:
    cfg = files.cfg
    with open(out / "front.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    units = {k: UNITS.get(k.rsplit("_", 1)[-1], "") for k in rows[0]}
    (out / "front.json").write_text(json.dumps({
        "generation": files.generation, "objectives": list(cfg.objectives),
        "episode_s": cfg.episode.duration_s, "worlds": worlds, "units": units,
        "config": to_dict(cfg),
        "solutions": rows}, indent=1))
    np.savez(out / "front.npz", X=files.X, F=files.F,
             **{k: np.array([r[k] for r in rows]) for k in rows[0]})


def _plots(out: Path, files: RunFiles, rows: list[dict]) -> None:
    from gaitevo.viz.plots import plot_curve, plot_front
    cfg = files.cfg
    if "duration" in cfg.objectives and "modification" in cfg.objectives:
        run = np.array([[r["run_walking_time_s"], r["run_modification_rad"]] for r in rows])
        sim = np.array([[r["duration_s"], r["mean_correction_rad"]] for r in rows])
        others = {} if np.allclose(run, sim, atol=1e-6) else {"native re-simulation": sim}
        plot_front(out / "front.png", run, ("walking time (s) →  better",
                                            "mean correction (rad) ↓ better"),
                   others=others, title=f"{cfg.name}: Pareto front (generation "
                   f"{files.generation})", front_label="Pareto front (the run)")
    metrics = [json.loads(line)
               for line in (files.run_dir / "metrics.jsonl").read_text().splitlines()]
    plot_curve(out / "hypervolume.png", [m["generation"] for m in metrics],
               {"hypervolume": [m["hypervolume"] for m in metrics]}, "generation",
               "hypervolume ↑ better", title=cfg.name)


def _solution(out: Path, files: RunFiles, k: int, row: dict, video: bool, pb, traj,
              shown, motions: bool = True) -> None:
    """Solution ``k``'s files from its motion: ``traj[T, nq]`` of the steps it
    ended standing, ``shown[n, nq]`` of every step simulated (the video's);
    ``motions``: also the joint table and the AMC and BVH motions."""
    from gaitevo.analysis.motion_export import write_amc, write_bvh
    from gaitevo.viz.plots import plot_joint_curves
    T = len(traj)
    t = (np.arange(T) + 1) * pb.dt
    q = traj[:, pb.layout.qpos_joint]
    qref = files.ref.arrays.q[:T]
    names = files.ref.joint_names
    if motions:
        with open(out / f"joints_{k}.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["time_s"] + [f"ref_{n}_rad" for n in names]
                       + [f"achieved_{n}_rad" for n in names])
            for i in range(T):
                w.writerow([f"{t[i]:.4f}"] + [f"{v:.6f}" for v in qref[i]]
                           + [f"{v:.6f}" for v in q[i]])
        write_amc(out / f"solution_{k}.amc", pb.model, traj, pb.dt)
        write_bvh(out / f"solution_{k}.bvh", pb.model, traj, pb.dt)
    plot_joint_curves(out / f"joints_{k}.png", t, names, {"reference": qref, "achieved": q},
                      title=f"solution {k}: walked {row['duration_s']:.2f} s, "
                            f"{row['distance_m']:.2f} m", max_seconds=3.0)
    frames, frame_dt = render_motion(pb, shown) if video and len(shown) else ([], 0.0)
    if frame_dt:
        from gaitevo.viz.video import write_video
        write_video(out / f"video_{k}.mp4", frames, fps=1.0 / frame_dt)


def write_report(out: Path, files: RunFiles, rows: list[dict], best: int,
                 rob: dict | None, own: dict | None = None, n_worlds: int = 1,
                 embed: bool = True) -> Path:
    """``report.html``: the export in one self-contained page (:mod:`gaitevo.viz.report`);
    ``embed``: its video and pictures inside the page (else links to the files beside
    it: one copy of each, in a folder that is kept together)."""
    import yaml
    from gaitevo.viz.report import run_page
    cfg, run = files.cfg, files.run_dir
    mpath = run / "metrics.jsonl"
    metrics = [json.loads(line) for line in mpath.read_text().splitlines() if line.strip()] \
        if mpath.exists() else []
    if rob is None:  # an earlier table of this solution, if there is one
        old = run / f"robustness_{best}.json"
        rob = json.loads(old.read_text()) if old.exists() else None
    sim_path = out / "similarity.json"
    sim = json.loads(sim_path.read_text()) if sim_path.exists() else None
    b = rows[best]
    summary = [("robot", cfg.robot),
               ("reference", ", ".join(cfg.reference.files) or "built-in normative gait"),
               ("generations", files.generation),
               ("wall time", f"{metrics[-1]['wall_s']:.0f} s" if metrics else "-"),
               ("physics steps", f"{sum(m.get('physics_steps', 0) for m in metrics):,.0f}"
                if metrics and "physics_steps" in metrics[-1] else "-"),
               ("worlds a generation", f"{cfg.episode.trials} ("
                + ("randomised" if not is_neutral(cfg.episode.perturb) else "the robot's own")
                + ")"),
               ("front", f"{len(rows)} solutions, {sum(r['on_front'] for r in rows)} on the "
                "re-simulated front"),
               (f"best walker (solution {best})",
                f"walked {b['duration_s']:.2f} s of {cfg.episode.duration_s:g} s, "
                f"{100 * b['walk_share']:.0f} % of {n_worlds} worlds; "
                f"{b['distance_m']:.2f} m of the reference's {b['reference_distance_m']:.2f} m, "
                f"heading {b['heading_deg']:+.1f} deg, {b['lateral_m']:+.2f} m sideways, "
                f"mean correction {b['mean_correction_rad']:.3f} rad"
                + _likeness(b.get("human_likeness")))]
    if own is not None:
        summary.append((f"solution {own['solution']} in the robot's own world",
                        f"walked {own['walked_s']:.2f} s, {own['distance_m']:.2f} m, heading "
                        f"{own['heading_deg']:+.1f} deg, {own['lateral_m']:+.2f} m sideways"
                        + _likeness(own.get("human_likeness"))))
    if rob:
        summary.append(("robustness", ", ".join(f"{k} {100 * v['walk_share']:.0f} %"
                                                for k, v in rob["kinds"].items())))
    images = {}
    for cap, name in ((f"Gait cycle of solution {best} against the human", "similarity.png"),
                      (f"Joint curves of solution {best}: reference and achieved",
                       f"joints_{best}.png"),
                      ("Where it falls", "robustness.png"), ("Front (matplotlib)", "front.png")):
        if (out / name).exists():
            images[cap] = out / name
    video = out / f"video_{best}.mp4"
    commands = [f"gaitevo run {run}/config.yaml --out {run.name}_again   # the same run again",
                f"gaitevo export {run}",
                f"gaitevo view {run} --solution {best}   # MuJoCo's viewer, real time",
                f"gaitevo evaluate {run} --solution {best} --robustness",
                f"python {run}/export/play_controller.py {run}/export/controller.json"
                "   # mujoco + numpy only"]
    page = run_page({"name": f"{cfg.name}: {run}", "lead": "gaitevo run report, written by "
                     "<code>gaitevo export</code>; everything below is embedded in this file.",
                     "summary": summary, "config_yaml": yaml.safe_dump(to_dict(cfg),
                                                                       sort_keys=False),
                     "rows": rows, "best": best, "metrics": metrics, "robustness": rob,
                     "similarity": sim, "images": images,
                     "video": video if video.exists() else None, "commands": commands,
                     "embed": embed})
    path = out / "report.html"
    path.write_text(page)
    return path


def _likeness(h) -> str:
    return "" if h is None else f", human-likeness {h:.0f}"


def _ids(ids, most: int = 8) -> str:
    return ", ".join(map(str, ids[:most])) + (", ..." if len(ids) > most else "")


def export(run_dir, solutions=None, video: bool = True, log=print,
           robustness_trials: int = DEFAULT_TRIALS, controller: int | None = None,
           embed: bool = True, compact: bool = False) -> Path:
    """Write ``RUN_DIR/export/`` (module docstring); returns its path.
    ``robustness_trials``: worlds per kind of the best walker's robustness
    table (0: none). ``controller``: the solution written as a standalone
    controller (:mod:`gaitevo.analysis.standalone`; default: the best walker).
    ``embed``: the report holds its video and pictures (else links to the files
    beside it). ``compact``: a folder to commit or share: the best walker's files
    only (no least-modified solution), no joint tables or AMC/BVH motions, the
    report linking its video and pictures."""
    from gaitevo.analysis.standalone import own_world, write_controller
    from gaitevo.analysis.motion_export import write_asf
    files = open_run(run_dir)
    pid = is_locked(files.run_dir)
    if pid is not None:
        raise GaitevoError(f"the run is live (gaitevo process {pid} holds it); export it when "
                           "it has finished or stopped", files.run_dir)
    chosen = None if solutions is None else list(solutions)
    for k in chosen or ():
        if not 0 <= k < len(files.X):
            raise GaitevoError(f"--solution {k}: the front has {len(files.X)} solutions")
    if controller is not None and not 0 <= controller < len(files.X):
        raise GaitevoError(f"--controller {controller}: the front has {len(files.X)} solutions")
    out = files.run_dir / "export"
    tmp = files.run_dir / f"export.tmp-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        # One native batch scores the front; the chosen solutions' motions
        # (tables, AMC/BVH, joint curves, videos) are then recorded in the
        # robot's own world, where a walker shows its walk.
        rows, res = front_rows(files)
        pb = res.problem
        _tables(tmp, files, rows, pb.episode.trials)
        _plots(tmp, files, rows)
        passed = checked_walker(files, passed=True)  # the walker the run's check passed
        best = best_walker(rows) if passed is None else passed
        chosen = ([best] if compact else choose(rows, best)) if chosen is None else chosen
        if chosen:
            rec = resimulate(own_world(files.cfg), files.ref, files.X[chosen], "native",
                             record=True).recorder
            motions = {k: rec.motion(i) for i, k in enumerate(chosen)}
            for k in chosen:
                _solution(tmp, files, k, rows[k], video, pb, *motions[k], motions=not compact)
            if not compact:
                write_asf(tmp / "robot.asf", pb.model, files.cfg.robot)
        k_ctrl = best if controller is None else controller
        c = write_controller(tmp, files, k_ctrl)
        log(f"controller {k_ctrl}: controller.json + play_controller.py (mujoco and numpy "
            f"only; walks {c['expected']['walked_s']:.2f} s in the robot's own world)")
        rob = None
        if robustness_trials:
            rob = robustness(files.run_dir, best, robustness_trials, files=files)
            write_robustness(tmp, rob)
            log(table(rob))
        from gaitevo.analysis.similarity import similarity, write as write_similarity
        try:
            write_similarity(tmp, similarity(files.run_dir, best, files=files))
        except GaitevoError as e:  # a capture no longer where the run found it
            log(f"gaitevo: no similarity report: {e}")
        write_report(tmp, files, rows, best, rob, {**c["expected"], "solution": k_ctrl},
                     n_worlds=pb.episode.trials, embed=embed and not compact)
        old = files.run_dir / f"export.old-{os.getpid()}"
        if out.exists():
            os.replace(out, old)
        os.replace(tmp, out)
        shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    off = [r["solution"] for r in rows if not r["on_front"]]
    if off:
        log(f"gaitevo: {files.run_dir}: {len(off)} of {len(rows)} front solutions are "
            f"dominated when re-simulated ({_ids(off)}; scored at a shorter curriculum horizon "
            "or in other worlds); front.csv marks them on_front false")
    log(f"wrote {out}: front of {len(rows)}, solutions {chosen}")
    return out

"""How robust a walker is: the share of perturbed worlds it walks, per kind, and where it falls.

:func:`robustness` re-simulates one front solution (native MuJoCo,
:func:`gaitevo.runner.build.resimulate`) in ``trials`` evaluation worlds for
each kind of :data:`KINDS` (one perturbation at a time, then all of them at
once), drawn apart from the worlds it was evolved in. A world counts as
walked when the controller neither falls nor lags the paced reference for the
whole episode. For every fall it records the time, the gait phase of the
reference at that step (0 at left heel strike) and, in worlds with pushes, the
last push that began before the fall: its direction in the robot's start
frame (0 deg pushes forward, 90 deg to the left) and how long before the fall
it began.

``gaitevo evaluate RUN --robustness`` prints the table and writes
``robustness.json`` and ``robustness.png``; every export writes them for its
best walker; ``gaitevo.load_run(RUN).robustness(k)`` returns the dict.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from gaitevo.rollout import PerturbConfig
from gaitevo.rollout.perturb import draws as perturb_draws
from gaitevo.rollout.problem import robot_mass
from gaitevo.runner.files import atomic_text
from gaitevo.runner.build import open_run, resimulate, world_keys
from gaitevo.analysis.evaluate import check_request, parse_perturb

PUSH = "push_dv={dv},push_s=0.1,push_every=2,push_jitter=1"

#: Kind -> ``--perturb`` text: the worlds of the robustness table. Pushes are the
#: velocity change their impulse gives the robot's whole mass (``push_dv``, m/s),
#: the same strength on every robot: 0.14 m/s is 10.2 N for 0.1 s on the 7.3 kg
#: QRIO, 4.4 N on the 3.15 kg OP3, 46.7 N on the 33.3 kg G1 (tables of gaitevo 0.3
#: and before pushed 10 and 20 N on every robot: 0.137 and 0.274 m/s on the QRIO).
KINDS = {
    "push 0.14 m/s": PUSH.format(dv=0.14),
    "noise 0.10": "noise=0.1",
    "start pose 0.02 rad": "init=0.02",
    "friction x0.7-1.3": "friction=0.7:1.3",
    "masses x0.9-1.1": "mass=0.9:1.1",
    "motors x0.9-1.1": "motor=0.9:1.1",
    "all at once": ",".join([PUSH.format(dv=0.14), "noise=0.1", "init=0.02", "friction=0.7:1.3",
                             "mass=0.9:1.1", "motor=0.9:1.1"]),
    "push 0.28 m/s": PUSH.format(dv=0.28),
}
DEFAULT_TRIALS = 50

#: Kinds a robust walker need not walk to ``need``: all of them at once has its own
#: bar (``need_all``), the double push is the stretch target (its name in the
#: tables of gaitevo 0.3 and before: "push 20 N").
NOT_SINGLE = ("all at once", "push 0.28 m/s", "push 20 N")


def is_robust(shares: dict, need: float = 0.9, need_all: float = 0.8) -> bool:
    """Whether a walker of ``shares`` (kind -> share of worlds walked, as
    :func:`robustness`'s kinds have it) is robust: at least ``need`` of every
    single kind's worlds and ``need_all`` of "all at once"; a kind not in
    ``shares`` is not asked."""
    return all(v >= need for n, v in shares.items() if n not in NOT_SINGLE) and \
        shares.get("all at once", 1.0) >= need_all


def _falls(res, pb, cfg, trials: int, seed: int, worlds=None) -> list[dict]:
    """Every fall of a one-controller re-simulation: the world (its index among the
    ``trials``), time, phase, last push; ``worlds``: the worlds simulated, if not all."""
    d = {k: np.asarray(v)[0] for k, v in res.diag.items()}
    p = pb.episode.perturb  # pushes in newtons for this robot
    draws = None
    ids = np.arange(trials) if worlds is None else np.asarray(worlds, int)
    if p.pushes:
        keys = world_keys(cfg, seed, None if worlds is None else ids)
        draws = perturb_draws(keys, p, pb.draw_sizes)
        t0, f = np.asarray(draws.push_t0), np.asarray(draws.push_f)
    phase = pb.reference.arrays.phase
    out = []
    for w in np.flatnonzero(d["fell"] > 0):
        t = float(d["duration_s"][w])
        step = min(int(round(t / pb.dt)), pb.n_steps - 1)
        fall = {"world": int(ids[w]), "time_s": t, "phase": float(phase[step])}
        if draws is not None:
            before = np.flatnonzero(t0[w] <= t + pb.dt)
            if len(before):
                i = before[-1]
                fall["push_deg"] = float(np.degrees(np.arctan2(f[w, i, 1], f[w, i, 0])))
                fall["push_n"] = float(np.hypot(*f[w, i]))
                fall["push_dv_mps"] = fall["push_n"] * p.push_s / robot_mass(pb.model)
                fall["push_before_s"] = float(t + pb.dt - t0[w, i])
        out.append(fall)
    return out


def robustness(run_dir, solution: int, trials: int = DEFAULT_TRIALS, seed: int = 0,
               kinds: dict | None = None, files=None, worlds=None) -> dict:
    """Solution ``solution`` of the run in ``trials`` worlds of each kind
    (module docstring); a JSON-ready dict. ``worlds``: only these of the ``trials``
    worlds (indices; each the same world as in the whole table: a sample of a table
    re-simulated at a fraction of its cost)."""
    files = files or open_run(run_dir)
    check_request(files, solution, trials, seed)
    rows, mass = {}, None
    for name, text in (kinds or KINDS).items():
        e = dataclasses.replace(files.cfg.episode, perturb=PerturbConfig(**parse_perturb(text)),
                                trials=trials)
        cfg = dataclasses.replace(files.cfg, episode=e)
        res = resimulate(cfg, files.ref, files.X[solution:solution + 1], "native", seed,
                         worlds=worlds)
        row = res.row(0)
        walked = (np.asarray(res.diag["fell"])[0] == 0)
        mass = robot_mass(res.problem.model)
        push = res.problem.episode.perturb.push_n
        rows[name] = {"perturb": text, "walk_share": float(walked.mean()),
                      **({"push_n": list(push)} if push[1] > 0 else {}),
                      "duration_s": row["duration_s"], "distance_m": row["distance_m"],
                      "heading_deg": row["heading_deg"],
                      "falls": _falls(res, res.problem, cfg, trials, seed, worlds)}
    out = {"solution": solution, "trials": trials, "seed": seed,
           "episode_s": float(files.cfg.episode.duration_s), "robot_mass_kg": mass,
           "kinds": rows,
           "combined_walk_share": rows.get("all at once", {}).get("walk_share")}
    note = units_note(out)
    return {**out, **({"push_note": note} if note else {})}


def table(rob: dict) -> str:
    """The robustness dict as a plain-text table."""
    lines = [f"solution {rob['solution']}: share of {rob['trials']} worlds walked for "
             f"{rob['episode_s']:g} s",
             f"{'kind':22s} {'walked':>7s} {'mean time':>10s} {'falls: mean phase':>18s}"]
    for name, r in rob["kinds"].items():
        falls = r["falls"]
        ph = f"{np.mean([f['phase'] for f in falls]):.2f}" if falls else "-"
        lines.append(f"{name:22s} {100 * r['walk_share']:6.0f}% {r['duration_s']:9.2f}s "
                     f"{ph:>18s}")
    note = rob.get("push_note")
    return "\n".join(lines + ([note] if note else []))


def units_note(rob: dict) -> str | None:
    """What the table's pushes are on this robot: ``push 0.14 m/s: 10.2 N for 0.1 s
    on this 7.3 kg robot`` (None for a table without the robot's mass, gaitevo 0.3
    and before, whose pushes were newtons on every robot)."""
    m = rob.get("robot_mass_kg")
    if not m:
        return None
    parts = [f"{name}: {r['push_n'][1]:.3g} N" for name, r in rob["kinds"].items()
             if name.startswith("push") and r.get("push_n")]
    return (f"pushes are the velocity change their impulse gives the robot's whole mass "
            f"({m:.3g} kg here), 0.1 s long: " + ", ".join(parts)) if parts else None


def write(out_dir, rob: dict, suffix: str = "") -> tuple[Path, Path]:
    """``robustness{suffix}.json`` and ``robustness{suffix}.png`` in ``out_dir``."""
    from gaitevo.viz.plots import plot_robustness
    out_dir = Path(out_dir)
    j = out_dir / f"robustness{suffix}.json"
    atomic_text(j, json.dumps(rob, indent=1))
    png = plot_robustness(out_dir / f"robustness{suffix}.png", rob)
    return j, png

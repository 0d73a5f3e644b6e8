"""``gaitevo evaluate``: one front solution re-simulated, in a world it names.

Re-simulation is :func:`gaitevo.runner.build.resimulate` (evaluation worlds
of their own, apart from evolution's). The world: ``own`` (the default), the
robot's own, unperturbed; ``run``, the run's randomised worlds (its
``episode.perturb``); or ``--perturb``, exactly the listed perturbations (the
rest off). Without ``--solution`` it is the run's chosen walker
(:func:`gaitevo.runner.build.chosen_walker`).
"""

from __future__ import annotations

import dataclasses
import math

from gaitevo.errors import GaitevoError
from gaitevo.rollout import PerturbConfig, pick_backend
from gaitevo.runner.build import chosen_walker, open_run, resimulate
from gaitevo.schema import validate

#: ``--perturb`` keys -> (PerturbConfig field, kind); ranges take ``lo:hi`` or one value.
PERTURB_KEYS = {
    "push": ("push_n", "range"), "push_dv": ("push_dv_mps", "range"), "push_s": ("push_s", "value"),
    "push_every": ("push_every_s", "value"), "push_jitter": ("push_jitter_s", "value"),
    "noise": ("sensor_noise", "value"), "init": ("init_noise_rad", "value"),
    "friction": ("friction", "range"), "mass": ("mass", "range"), "com": ("com_m", "value"),
    "motor": ("motor_strength", "range"), "delay": ("delay_p", "value"),
}


def _number(key: str, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise GaitevoError(f"--perturb {key}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise GaitevoError(f"--perturb {key}: {text!r} is not a finite number")
    return v


def parse_perturb(text: str | None) -> dict:
    """``push=10,noise=0.1,friction=0.7:1.3`` -> ``{PerturbConfig field: value}``."""
    out = {}
    for item in filter(None, (text or "").split(",")):
        if "=" not in item:
            raise GaitevoError(f"--perturb: expected key=value, got {item!r}")
        k, v = (s.strip() for s in item.split("=", 1))
        if k not in PERTURB_KEYS:
            raise GaitevoError(f"--perturb: unknown key {k!r} ({', '.join(PERTURB_KEYS)})")
        field, kind = PERTURB_KEYS[k]
        if kind == "value":
            out[field] = _number(k, v)
        else:
            parts = [_number(k, p) for p in v.split(":")]
            if len(parts) > 2:
                raise GaitevoError(f"--perturb {k}: one value or lo:hi, got {v!r}")
            out[field] = (parts[0], parts[-1])
    try:
        validate(PerturbConfig(**out))
    except GaitevoError as e:
        raise GaitevoError(f"--perturb: {e}") from None
    return out


WORLDS = ("own", "run")


def perturbed_config(cfg, perturb: dict | None, world: str = "run"):
    """``cfg`` with exactly the perturbations in ``perturb`` (the rest off);
    ``None``: the world ``world`` names (``run``: the run's own perturbation
    settings; ``own``: none, the robot's own world)."""
    if perturb is None:
        if world not in WORLDS:
            raise GaitevoError(f"--world {world!r}: one of {', '.join(WORLDS)}")
        perturb = {} if world == "own" else None
        if perturb is None:
            return cfg
    e = dataclasses.replace(cfg.episode, perturb=PerturbConfig(**perturb))
    return dataclasses.replace(cfg, episode=e)


def check_request(files, solution: int, trials: int, seed: int) -> None:
    """A re-simulation's solution, trials and seed are in range (one clear line)."""
    if not 0 <= solution < len(files.X):
        raise GaitevoError(f"--solution {solution}: the front has {len(files.X)} solutions")
    if not 1 <= trials <= 10_000:
        raise GaitevoError(f"--trials {trials}: must be in [1, 10000]")
    if seed < 0:
        raise GaitevoError(f"--seed {seed}: must be >= 0")


def evaluate(run_dir, solution: int | None = None, native: bool = False,
             perturb: dict | None = None, trials: int = 1, seed: int = 0,
             world: str = "own") -> dict:
    """Re-simulate front solution ``solution`` (None: the run's chosen walker) in
    ``trials`` worlds of ``world`` or ``perturb`` (module docstring); a summary dict."""
    files = open_run(run_dir)
    solution = chosen_walker(files) if solution is None else solution
    check_request(files, solution, trials, seed)
    cfg = perturbed_config(files.cfg, perturb, world)
    cfg = dataclasses.replace(cfg, episode=dataclasses.replace(cfg.episode, trials=trials))
    res = resimulate(cfg, files.ref, files.X[solution:solution + 1],
                     "native" if native else pick_backend("auto"), seed)
    return {"solution": solution, "backend": res.backend, "trials": trials, **res.row(0),
            "episode_s": float(res.problem.episode_s),
            "world": "perturb" if perturb is not None else world,
            "perturb": {k: v for k, v in (perturb or {}).items()}}


def summary_line(res: dict) -> str:
    if res["trials"] > 1:
        state = f"mean of {res['trials']} trials"
    else:
        state = "fell" if res["fell"] else "walked the whole episode"
    where = {"own": "the robot's own world", "run": "the run's worlds",
             "perturb": "the --perturb worlds"}.get(res.get("world"), "")
    line = (f"solution {res['solution']} ({res['backend']}, {where}): {state}: "
            f"{res['duration_s']:.2f} of {res['episode_s']:.2f} s, "
            f"{res['distance_m']:.2f} m of the reference's {res['reference_distance_m']:.2f} m, "
            f"heading {res['heading_deg']:+.1f} deg, "
            f"mean correction {res['mean_correction_rad']:.4f} rad")
    if res.get("human_likeness") is not None:
        line += f", human-likeness {res['human_likeness']:.0f}"
    if res["trials"] > 1:
        line += f", {100 * res['walk_share']:.0f}% of {res['trials']} trials walked"
    return line

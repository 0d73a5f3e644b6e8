"""Re-simulate a run's controllers: ``gaitevo evaluate`` and what export needs.

Evaluation worlds are drawn from a key of their own
(``fold_in(key(seed), EVAL_TAG)``, a tag no generation reaches), so the
pushes, noise and physics a controller is tested in are independent of
those it was evolved in. ``--perturb`` sets exactly the listed perturbations
(the rest are off); without it the run's own perturbation settings apply.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import jax
import numpy as np

from gaitevo.errors import GaitevoError, InputFormatError
from gaitevo.reference import load_reference
from gaitevo.rollout import PerturbConfig, make_evaluator, pick_backend
from gaitevo.runner.config import load_run_config
from gaitevo.runner.run import make_problem_from
from gaitevo.schema import validate

EVAL_TAG = 2**31 - 1

#: ``--perturb`` keys -> (PerturbConfig field, kind); ranges take ``lo:hi`` or one value.
PERTURB_KEYS = {
    "push": ("push_n", "range"), "push_s": ("push_s", "value"),
    "push_every": ("push_every_s", "value"), "push_jitter": ("push_jitter_s", "value"),
    "noise": ("sensor_noise", "value"), "init": ("init_noise_rad", "value"),
    "friction": ("friction", "range"), "mass": ("mass", "range"), "com": ("com_m", "value"),
    "motor": ("motor_strength", "range"), "delay": ("delay_p", "value"),
}


@dataclasses.dataclass
class RunFiles:
    run_dir: Path
    cfg: object
    ref: object
    X: np.ndarray
    F: np.ndarray
    generation: int


def open_run(run_dir) -> RunFiles:
    """A finished (or checkpointed) run's config, reference and front."""
    run_dir = Path(run_dir)
    for f in ("config.yaml", "reference.npz", "front.npz"):
        if not (run_dir / f).exists():
            raise GaitevoError(f"not a finished gaitevo run (no {f})", run_dir)
    cfg = load_run_config(run_dir / "config.yaml")
    ref = load_reference(run_dir / "reference.npz")
    try:
        with np.load(run_dir / "front.npz") as z:
            X, F, g = z["X"], z["F"], int(z["generation"])
    except Exception as e:  # noqa: BLE001 - any damage: one line
        raise InputFormatError(f"front.npz unreadable ({type(e).__name__})", run_dir) from None
    if X.ndim != 2 or len(X) == 0 or len(X) != len(F) or not np.all(np.isfinite(X)):
        raise InputFormatError("front.npz holds no finite front", run_dir)
    return RunFiles(run_dir, cfg, ref, X, F, g)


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


def perturbed_config(cfg, perturb: dict | None):
    """``cfg`` with exactly the perturbations in ``perturb`` (the rest off);
    ``None``: the run's own."""
    if perturb is None:
        return cfg
    e = dataclasses.replace(cfg.episode, perturb=PerturbConfig(**perturb))
    return dataclasses.replace(cfg, episode=e)


def eval_key(cfg, seed: int = 0):
    return jax.random.fold_in(jax.random.key(cfg.seed + seed), EVAL_TAG)


def evaluate(run_dir, solution: int, native: bool = False, perturb: dict | None = None,
             trials: int = 1, seed: int = 0) -> dict:
    """Re-simulate front solution ``solution`` in ``trials`` worlds; a summary dict."""
    files = open_run(run_dir)
    if not 0 <= solution < len(files.X):
        raise GaitevoError(f"--solution {solution}: the front has {len(files.X)} solutions")
    if not 1 <= trials <= 10_000:
        raise GaitevoError(f"--trials {trials}: must be in [1, 10000]")
    if seed < 0:
        raise GaitevoError(f"--seed {seed}: must be >= 0")
    cfg = perturbed_config(files.cfg, perturb)
    cfg = dataclasses.replace(cfg, episode=dataclasses.replace(cfg.episode, trials=trials))
    backend = "native" if native else pick_backend("auto")
    pb = make_problem_from(cfg, files.ref, backend)
    ev = make_evaluator(pb, cfg.objectives, backend, cfg.microbatch)
    _, d = ev(files.X[solution:solution + 1], eval_key(cfg, seed))
    d = {k: np.asarray(v)[0] for k, v in d.items()}
    walked = d["fell"] == 0
    return {"solution": solution, "backend": ev.backend, "trials": trials,
            "duration_s": float(d["duration_s"].mean()), "fell": bool(d["fell"][0]),
            "distance_m": float(d["distance_m"].mean()),
            "heading_deg": float(d["heading_deg"].mean()),
            "lateral_m": float(d["lateral_m"].mean()),
            "reference_distance_m": float(pb.context.reference_distance_m),
            "mean_correction_rad": float(d["mean_correction_rad"].mean()),
            "episode_s": float(pb.episode_s), "walk_share": float(walked.mean()),
            "perturb": {k: v for k, v in (perturb or {}).items()}}


def summary_line(res: dict) -> str:
    if res["trials"] > 1:
        state = f"mean of {res['trials']} trials"
    else:
        state = "fell" if res["fell"] else "walked the whole episode"
    line = (f"solution {res['solution']} ({res['backend']}): {state}: "
            f"{res['duration_s']:.2f} of {res['episode_s']:.2f} s, "
            f"{res['distance_m']:.2f} m of the reference's {res['reference_distance_m']:.2f} m, "
            f"heading {res['heading_deg']:+.1f} deg, "
            f"mean correction {res['mean_correction_rad']:.4f} rad")
    if res["trials"] > 1:
        line += f", {100 * res['walk_share']:.0f}% of {res['trials']} trials walked"
    return line

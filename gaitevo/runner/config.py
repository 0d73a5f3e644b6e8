"""Experiment configuration: plain frozen dataclasses, read from YAML and validated.

Every key has a type, a default and (where it matters) a range; units are in
the names. ``load_config`` reports the first problem as one line naming the
key and, for a misspelt key, the closest valid one::

    configs/x.yaml: unknown key 'episode.duraton_s' (did you mean 'episode.duration_s'?)

``--set a.b=value`` overrides are applied to the YAML tree before validation,
with ``value`` parsed as YAML (``--set population=64``, ``--set
controller.hidden=[8,8]``).
"""

from __future__ import annotations

import dataclasses
import difflib
import os
import typing
from pathlib import Path

import yaml

from gaitevo.errors import ConfigError, read_yaml_mapping
from gaitevo.policy.mlp import ACTIVATIONS, DEFAULT_JOINTS

ALGORITHMS = ("nsga2", "cmaes", "openes", "snes", "random")


@dataclasses.dataclass(frozen=True)
class ReferenceCfg:
    """``files``: empty for the built-in normative gait, one ``.npz`` reference,
    one ``.bvh``, or ``[ASF, AMC]`` (relative paths: from the config's folder)."""

    files: tuple[str, ...] = ()
    control_hz: float = 50.0
    duration_s: float = 20.0
    time_scale: str = "froude"  # "froude" or a number: robot s per human s
    speed: float = 1.0
    ramp_in_s: float = 1.0
    sole_tilt: float = 0.0  # 0: soles kept level; 1: the human's heel strikes and toe-offs
    amplitude: float = 1.0  # scale of the joints' excursions from the stance pose
    symmetric: bool = False  # mirror-average the stride (removes the capture's left-right asymmetry)


@dataclasses.dataclass(frozen=True)
class ControllerCfg:
    hidden: tuple[int, ...] = (16,)
    activation: str = "tanh"
    max_delta_rad: float = 0.3
    joints: tuple[str, ...] = DEFAULT_JOINTS
    joint_errors: bool = False


@dataclasses.dataclass(frozen=True)
class EpisodeCfg:
    duration_s: float = 4.0
    fall_height_frac: float = 0.7
    fall_tilt_rad: float = 0.8
    fall_max_lag_m: float | None = None  # also a fall: this far behind the reference (m) ...
    fall_max_lag_frac: float = 0.0  # ... plus this fraction of the reference's travel so far
    init_noise_rad: float = 0.0
    sensor_noise: float = 0.0
    friction_range: tuple[float, float] = (1.0, 1.0)
    mass_range: tuple[float, float] = (1.0, 1.0)
    push_n: float = 0.0


@dataclasses.dataclass(frozen=True)
class AlgorithmCfg:
    """NSGA-II settings, and the single-objective baselines' (``weights`` of
    the weighted sum of the objectives in minimisation form, ``es_sigma``,
    ``learning_rate``). ``islands > 1`` (NSGA-II only) splits the population
    into that many sub-populations evolved side by side in one batch, with
    the best ``migrants`` of each moving to the next every ``migrate_every``
    generations (:mod:`gaitevo.evo.islands`)."""

    name: str = "nsga2"
    weight_bound: float = 3.0
    init_sigma: float = 0.3
    eta_c: float = 15.0
    p_crossover: float = 0.9
    mutation: str = "gaussian"
    sigma: float = 0.02
    p_mutation: float = 0.1
    eta_m: float = 20.0
    weights: tuple[float, ...] = (1.0, 1.0)
    es_sigma: float = 0.1
    learning_rate: float = 0.05
    islands: int = 1
    migrate_every: int = 10  # generations
    migrants: int = 2  # per island and migration


@dataclasses.dataclass(frozen=True)
class PhysicsCfg:
    solver: str = "auto"  # auto | newton | cg
    iterations: int | None = None
    ls_iterations: int | None = None


@dataclasses.dataclass(frozen=True)
class CheckpointCfg:
    every: int = 5  # generations between checkpoints
    max_to_keep: int = 2


@dataclasses.dataclass(frozen=True)
class Config:
    name: str = "default"
    robot: str = "qrio"
    reference: ReferenceCfg = ReferenceCfg()
    controller: ControllerCfg = ControllerCfg()
    episode: EpisodeCfg = EpisodeCfg()
    objectives: tuple[str, ...] = ("duration", "modification")
    algorithm: AlgorithmCfg = AlgorithmCfg()
    population: int = 32
    generations: int = 20
    time_limit_s: float | None = None  # stop at the first checkpoint past this wall time (s, per invocation)
    seed: int = 0
    backend: str = "auto"  # auto | mjx | native
    microbatch: int | None = None
    physics: PhysicsCfg = PhysicsCfg()
    checkpoint: CheckpointCfg = CheckpointCfg()
    output_dir: str = "runs"


def _check(cond, key, msg):
    if not cond:
        raise ConfigError(f"{key}: {msg}")


def validate(c: Config) -> Config:
    from gaitevo.objectives import REGISTRY
    _check(c.population >= 4 and c.population % 2 == 0, "population", "must be even and >= 4")
    _check(c.generations >= 0, "generations", "must be >= 0")
    _check(c.time_limit_s is None or c.time_limit_s > 0, "time_limit_s", "must be > 0 (or null)")
    _check(c.backend in ("auto", "mjx", "native"), "backend", "must be auto, mjx or native")
    _check(c.microbatch is None or c.microbatch >= 1, "microbatch", "must be >= 1")
    _check(1 <= len(c.objectives) <= 3, "objectives", "choose one to three")
    for o in c.objectives:
        _check(o in REGISTRY, "objectives",
               f"unknown objective {o!r} (valid: {', '.join(REGISTRY)})")
    _check(len(set(c.objectives)) == len(c.objectives), "objectives", "listed twice")
    r = c.reference
    _check(r.control_hz > 0, "reference.control_hz", "must be > 0")
    _check(r.duration_s > 0, "reference.duration_s", "must be > 0")
    _check(r.speed > 0, "reference.speed", "must be > 0")
    _check(r.ramp_in_s >= 0, "reference.ramp_in_s", "must be >= 0")
    _check(0 <= r.sole_tilt <= 1, "reference.sole_tilt", "must be in [0, 1]")
    _check(0 < r.amplitude <= 1.5, "reference.amplitude", "must be in (0, 1.5]")
    if r.time_scale != "froude":
        try:
            _check(float(r.time_scale) > 0, "reference.time_scale", "must be > 0")
        except ValueError:
            raise ConfigError("reference.time_scale: 'froude' or a number") from None
    _check(len(r.files) <= 2, "reference.files", "at most two files (ASF and AMC)")
    k = c.controller
    _check(k.activation in ACTIVATIONS, "controller.activation", f"one of {', '.join(ACTIVATIONS)}")
    _check(0 < k.max_delta_rad <= 1.5, "controller.max_delta_rad", "must be in (0, 1.5]")
    _check(all(h >= 1 for h in k.hidden), "controller.hidden", "widths must be >= 1")
    _check(len(k.joints) >= 1, "controller.joints", "at least one joint")
    e = c.episode
    _check(e.duration_s > 0, "episode.duration_s", "must be > 0")
    _check(e.duration_s <= r.duration_s, "episode.duration_s",
           f"must be <= reference.duration_s ({r.duration_s:g})")
    _check(0 < e.fall_height_frac < 1, "episode.fall_height_frac", "must be in (0, 1)")
    _check(0 < e.fall_tilt_rad < 3.2, "episode.fall_tilt_rad", "must be in (0, pi)")
    _check(e.fall_max_lag_m is None or e.fall_max_lag_m > 0, "episode.fall_max_lag_m",
           "must be > 0 (or null: no limit)")
    _check(0 <= e.fall_max_lag_frac < 1, "episode.fall_max_lag_frac", "must be in [0, 1)")
    for name in ("friction_range", "mass_range"):
        lo, hi = getattr(e, name)
        _check(0 < lo <= hi, f"episode.{name}", "must be 0 < lo <= hi")
    a = c.algorithm
    _check(a.name in ALGORITHMS, "algorithm.name", f"one of {', '.join(ALGORITHMS)}")
    _check(a.mutation in ("gaussian", "polynomial"), "algorithm.mutation",
           "gaussian or polynomial")
    _check(0 <= a.p_crossover <= 1, "algorithm.p_crossover", "must be in [0, 1]")
    _check(0 <= a.p_mutation <= 1, "algorithm.p_mutation", "must be in [0, 1]")
    _check(a.weight_bound > 0, "algorithm.weight_bound", "must be > 0")
    _check(a.islands >= 1 and c.population % a.islands == 0
           and (c.population // a.islands) % 2 == 0 and c.population // a.islands >= 4,
           "algorithm.islands", f"must split population {c.population} into even islands of >= 4")
    _check(a.islands == 1 or a.name == "nsga2", "algorithm.islands", "only for nsga2")
    _check(a.migrate_every >= 1, "algorithm.migrate_every", "must be >= 1")
    _check(a.islands == 1 or 0 <= a.migrants < c.population // a.islands // 2,
           "algorithm.migrants", "must be >= 0 and less than half an island")
    _check(a.sigma > 0 and a.es_sigma > 0, "algorithm.sigma", "must be > 0")
    _check(len(a.weights) == len(c.objectives), "algorithm.weights",
           f"one weight per objective ({len(c.objectives)})")
    _check(c.physics.solver in ("auto", "newton", "cg"), "physics.solver", "auto, newton or cg")
    _check(c.checkpoint.every >= 1, "checkpoint.every", "must be >= 1")
    _check(c.checkpoint.max_to_keep >= 1, "checkpoint.max_to_keep", "must be >= 1")
    return c


def _fields(cls):
    hints = typing.get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls)}


def _convert(value, tp, key):
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{key}: expected a mapping, got {type(value).__name__}")
        return _build(tp, value, key + ".")
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)][0]
        return _convert(value, inner, key)
    if origin is tuple:
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected a list, got {type(value).__name__} {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{key}: expected {len(args)} values, got {len(value)}")
        return tuple(_convert(v, t, f"{key}[{i}]") for i, (v, t) in enumerate(zip(value, args)))
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        return float(value)
    if tp is str:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return str(value)
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    raise ConfigError(f"{key}: unsupported type")  # pragma: no cover


def _all_keys(cls, prefix=""):
    out = []
    for name, tp in _fields(cls).items():
        out.append(prefix + name)
        if dataclasses.is_dataclass(tp):
            out += _all_keys(tp, prefix + name + ".")
    return out


def _build(cls, raw: dict, prefix: str = ""):
    fields = _fields(cls)
    kwargs = {}
    for k, v in raw.items():
        full = prefix + str(k)
        if k not in fields:
            close = difflib.get_close_matches(full, _all_keys(Config), n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(f"unknown key {full!r}{hint}")
        kwargs[k] = _convert(v, fields[k], full)
    return cls(**kwargs)


def apply_overrides(raw: dict, overrides) -> dict:
    for item in overrides or ():
        if "=" not in item:
            raise ConfigError(f"--set {item!r}: expected key=value")
        key, text = item.split("=", 1)
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            value = text
        node = raw
        parts = key.strip().split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ConfigError(f"--set {key}: {p!r} is not a mapping")
        node[parts[-1]] = value
    return raw


def config_from_dict(raw: dict, where: str | None = None, overrides=()) -> Config:
    raw = apply_overrides(dict(raw or {}), overrides)
    try:
        return validate(_build(Config, raw))
    except ConfigError as e:
        if where:
            raise ConfigError(str(e), where) from None
        raise


def load_config(path: str | os.PathLike, overrides=()) -> Config:
    """Read, override, validate and resolve (reference paths made absolute)."""
    path = Path(path)
    raw = read_yaml_mapping(path, ConfigError, "config")
    cfg = config_from_dict(raw, str(path), overrides)
    files = tuple(str((path.parent / f).resolve()) if not Path(f).is_absolute() else f
                  for f in cfg.reference.files)
    return dataclasses.replace(cfg, reference=dataclasses.replace(cfg.reference, files=files))


def to_dict(cfg) -> dict:
    """Plain data (lists, not tuples) for YAML/JSON."""
    def conv(x):
        if dataclasses.is_dataclass(x):
            return {f.name: conv(getattr(x, f.name)) for f in dataclasses.fields(x)}
        if isinstance(x, tuple):
            return [conv(v) for v in x]
        return x
    return conv(cfg)


def save_config(cfg: Config, path: str | os.PathLike) -> None:
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(yaml.safe_dump(to_dict(cfg), sort_keys=False))
    os.replace(tmp, path)

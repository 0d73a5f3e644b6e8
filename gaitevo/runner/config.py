"""The experiment config: the stages' own dataclasses nested in :class:`Config`, read from YAML.

There is one schema. ``Config.reference`` *is* the
:class:`~gaitevo.reference.ReferenceOptions` the reference builder takes,
``Config.episode`` the :class:`~gaitevo.rollout.EpisodeConfig` both backends
simulate, ``Config.algorithm`` the algorithm's own config class (chosen by
``algorithm.name`` from :data:`gaitevo.evo.ALGORITHMS`), and so on; each field
carries its unit and description (``gaitevo config keys``) and each dataclass
checks itself (:func:`gaitevo.schema.validate`).

:func:`load_config` reports the first problem as one line naming the file
and the key and, for a misspelt key, the closest valid one::

    configs/x.yaml: unknown key 'episode.duraton_s' (did you mean 'episode.duration_s'?)

``--set a.b=value`` overrides are applied to the YAML tree before validation,
with ``value`` parsed as YAML (``--set population=64``, ``--set
controller.hidden=[8,8]``).
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import os
import typing
from pathlib import Path

import yaml

from gaitevo.errors import ConfigError
from gaitevo.evo import ALGORITHMS, AlgorithmConfig, NSGA2Config, config_class
from gaitevo.objectives import REGISTRY as OBJECTIVES
from gaitevo.policy.mlp import BALANCE_JOINTS, PolicyConfig
from gaitevo.reference.options import ReferenceOptions
from gaitevo.robot import PhysicsConfig
from gaitevo.rollout.curriculum import CurriculumConfig
from gaitevo.rollout.backends import BACKEND_CHOICES
from gaitevo.rollout.logic import EpisodeConfig
from gaitevo.rollout.perturb import PerturbConfig
from gaitevo.runner.checkpoint import CheckpointConfig
from gaitevo.runner.walker_check import WALKER_PICKS, WALKER_STRENGTHS
from gaitevo.yamlio import read_yaml_mapping
from gaitevo.schema import Invalid, finite, param, require, validate


#: The worlds a default run evolves in (``episode.perturb``): pushes of up to 0.2 m/s
#: (the velocity change of the robot's whole mass: 14.6 N for 0.1 s on the 7.3 kg
#: QRIO; gaitevo 0.3 pushed up to 15 N on every robot) every 2 s (up to 1 s late, in
#: random directions), sensor noise 0.12,
#: start pose 0.025 rad, friction x0.6-1.4, link masses x0.85-1.15 and centres of
#: mass 5 mm, motor strength x0.9-1.1: a little past what a walker is tested
#: with (:mod:`gaitevo.analysis.robustness`). docs/ABLATIONS.md has the A/Bs.
ROBUST_WORLDS = PerturbConfig(push_dv_mps=(0.0, 0.2), push_s=0.1, push_every_s=2.0,
                              push_jitter_s=1.0, sensor_noise=0.12, init_noise_rad=0.025,
                              friction=(0.6, 1.4), mass=(0.85, 1.15), com_m=0.005,
                              motor_strength=(0.9, 1.1))


@dataclasses.dataclass(frozen=True)
class Config:
    """A run: what to walk, with which robot, controller, search and budget."""

    name: str = param("default", "", "run name (the run folder under output_dir)")
    robot: str = param("qrio", "", "built-in robot, robot YAML, MJCF path or menagerie:NAME")
    reference: ReferenceOptions = ReferenceOptions()
    controller: PolicyConfig = PolicyConfig(velocity=True, joints=BALANCE_JOINTS, symmetric=True)
    # each controller walks 4 worlds a generation (the same 4 for all): the robot's
    # own and 3 randomised ones; its walking time is the lower quartile of the 4
    episode: EpisodeConfig = EpisodeConfig(perturb=ROBUST_WORLDS, trials=4,
                                           aggregate="quantile", aggregate_q=0.25,
                                           nominal_trial=True)
    # perturbations grow with the horizon, from 30 % at 2 s to full strength at 20 s
    curriculum: CurriculumConfig = CurriculumConfig(perturb_start=0.3)
    objectives: tuple[str, ...] = param(("duration", "modification"), "",
                                        "one to three of gaitevo.objectives.REGISTRY")
    # the 32 best parents scored again each generation in the offspring's worlds
    algorithm: AlgorithmConfig = NSGA2Config(es="snes", reevaluate=True, reevaluate_top=32)
    population: int = param(128, "", "controllers per generation (even)", max_value=2**24)
    init_from: str | None = param(None, "", "a run folder whose newest readable checkpoint's "
                                  "population, longest walkers first, is the first population "
                                  "(repeated with noise of algorithm.init_sigma to fill "
                                  "population; same controller and robot; a robust phase "
                                  "seeded by another run's walkers); null: the no-correction "
                                  "controller and its neighbours")
    generations: int = param(400, "", "generations in all (resume can extend)",
                             max_value=10**7)
    time_limit_s: float | None = param(1200.0, "s", "stop at the first checkpoint past this "
                                       "wall time, per invocation (null: none)")
    seed: int = param(0, "", "the run's random seed, 0 <= seed < 2**63")
    backend: str = param("auto", "", "auto (mjx with a GPU, else native), mjx or native")
    microbatch: int | None = param(None, "", "MJX: episodes per chunk on each device, for "
                                   "device-count-independent numbers (null: all at once)")
    physics: PhysicsConfig = PhysicsConfig()
    checkpoint: CheckpointConfig = CheckpointConfig()
    output_dir: str = param("runs", "", "where run folders go (relative: the working folder)")
    stop_at_walker: bool = param(True, "", "stop (with a checkpoint) at the generation a "
                                 "controller first walked the whole episode in every trial")
    walker_worlds: int = param(64, "", "randomised worlds: a walker must also walk "
                               "walker_share of this many fresh worlds to stop the run (0: "
                               "no such check)", max_value=4096)
    walker_share: float = param(0.85, "", "share of the walker_worlds fresh worlds (with "
                                "walker_apart: of each half), at walker_strength's "
                                "strengths, that a walker must walk")
    walker_strength: str = param("table", "", "the walker check's worlds: table (the "
                                 "robustness table's strengths, what a robust walker is "
                                 "measured at, each kind a scale of the episodes' ranges: "
                                 "noise 0.10, start pose 0.02 rad, friction x0.7-1.3, masses "
                                 "x0.9-1.1, motors x0.9-1.1, pushes the episodes' own) or "
                                 "full (the episodes' own ranges at full strength, harder; "
                                 "run folders of before)")
    walker_candidates: int = param(1, "", "first-front controllers the walker check "
                                   "tries (longest walk, then least modification, first); "
                                   "the best share of them counts", max_value=64)
    walker_pick: str = param("first", "", "which of the candidates that walk walker_share "
                             "the run takes: first (the front's order: longest walk, then "
                             "least modification) or human (the highest mean human-likeness "
                             "in the check's worlds)")
    walker_apart: bool = param(True, "", "half of the walker check's worlds have every kind "
                               "of perturbation (at walker_strength's strengths), half one "
                               "kind alone (pushes, sensor noise, start pose, ...), as the "
                               "robustness table's; a "
                               "controller's share is the lesser of the halves' (false: every "
                               "kind in every world, as evolution's)")
    walker_rescore: bool = param(True, "", "after a failed walker check, its candidates are "
                                 "scored by the check's worlds (every objective, aggregated "
                                 "as in evolution) in place of their generation's: a lucky "
                                 "score does not stay on the front (NSGA-II with one "
                                 "population; islands and other algorithms keep theirs)")
    walker_in_batch: bool = param(False, "", "the walker check's episodes run in the next "
                                  "generation's batch, padded lanes when there is none: one "
                                  "program and no wait of its own, for a GPU, where a wider "
                                  "batch costs about what a narrow one does; the check is of "
                                  "the generation before, and when it passes the run stops "
                                  "there (the generation it ran in is dropped)")
    export: bool = param(True, "", "export the front when the run ends (tables, plots, "
                         "motions, a video of the best walker)")

    def check(self):
        require(self.name and "/" not in self.name and self.name not in (".", ".."), "name",
                "a folder name (no '/')")
        require(4 <= self.population <= 2**24 and self.population % 2 == 0, "population",
                "must be even and >= 4")
        require(0 <= self.generations <= 10**7, "generations", "must be >= 0")
        require(self.time_limit_s is None or (finite(self.time_limit_s) and self.time_limit_s > 0),
                "time_limit_s", "must be > 0 (or null)")
        require(self.init_from is None or self.init_from.strip() != "", "init_from",
                "must be a run folder (or null)")
        require(0 <= self.seed < 2**63, "seed", "must be an integer in [0, 2**63)")
        require(self.backend in BACKEND_CHOICES, "backend",
                f"must be one of {', '.join(BACKEND_CHOICES)}")
        require(self.microbatch is None or 1 <= self.microbatch <= 2**24, "microbatch",
                "must be >= 1 (or null)")
        require(0 <= self.walker_worlds <= 4096, "walker_worlds", "must be in [0, 4096]")
        require(1 <= self.walker_candidates <= 64, "walker_candidates", "must be in [1, 64]")
        require(self.walker_strength in WALKER_STRENGTHS, "walker_strength",
                f"must be one of {', '.join(WALKER_STRENGTHS)}")
        require(self.walker_pick in WALKER_PICKS, "walker_pick",
                f"must be one of {', '.join(WALKER_PICKS)}")
        require(not self.walker_apart or self.walker_worlds == 0 or self.walker_worlds >= 2,
                "walker_worlds", "must be 0 or >= 2 with walker_apart (half of the worlds "
                "with one kind alone)")
        require(finite(self.walker_share) and 0 < self.walker_share <= 1, "walker_share",
                "must be in (0, 1]")
        require(1 <= len(self.objectives) <= 3, "objectives", "choose one to three")
        for o in self.objectives:
            require(o in OBJECTIVES, "objectives",
                    f"unknown objective {o!r} (valid: {', '.join(OBJECTIVES)})")
        require(len(set(self.objectives)) == len(self.objectives), "objectives", "listed twice")
        require(self.episode.duration_s <= self.reference.duration_s + 1e-9, "episode.duration_s",
                f"must be <= reference.duration_s ({self.reference.duration_s:g})")
        try:
            self.algorithm.check_run(self.population, self.objectives)
        except Invalid as e:
            raise Invalid(f"algorithm.{e.key}", e.message) from None


# ------------------------------------------------------------------ loader


def _fields(cls):
    hints = typing.get_type_hints(cls)
    return {f.name: (hints[f.name], f) for f in dataclasses.fields(cls)}


def _number(value, tp, key, meta):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = "an integer" if tp is int else "a number"
        raise ConfigError(f"{key}: expected {kind}, got {value!r}")
    if tp is int and not isinstance(value, int):
        raise ConfigError(f"{key}: expected an integer, got {value!r}")
    if tp is float:
        if math.isnan(value) or (math.isinf(value) and not meta.get("allow_inf")):
            raise ConfigError(f"{key}: expected a finite number, got {value!r}")
        value = float(value)
    top = meta.get("max_value")
    if top is not None and value > top:
        raise ConfigError(f"{key}: {value:g} is more than {top:g}")
    if tp is int and not -2**63 <= value < 2**63:
        raise ConfigError(f"{key}: {value} is out of range")
    return value


def _convert(value, tp, key, meta=None, default=None):
    """``value`` as type ``tp``; a mapping for a dataclass section fills the keys
    it lacks from ``default``, the enclosing dataclass's default for that field
    (so :class:`Config`'s defaults hold, however little a config names)."""
    meta = meta or {}
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if isinstance(tp, type) and issubclass(tp, AlgorithmConfig):
        if not isinstance(value, dict):
            raise ConfigError(f"{key}: expected a mapping, got {type(value).__name__}")
        cls = config_class(str(value.get("name", getattr(default, "name", tp.name))))
        return _build(cls, value, key + ".", default if type(default) is cls else None)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{key}: expected a mapping, got {type(value).__name__}")
        return _build(tp, value, key + ".", default if type(default) is tp else None)
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        if value is None and type(None) in args:
            return None
        return _convert(value, [a for a in args if a is not type(None)][0], key, meta)
    if origin is tuple:
        if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected a list, got {type(value).__name__} {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            if len(value) > 10_000:
                raise ConfigError(f"{key}: {len(value)} values; at most 10,000")
            return tuple(_convert(v, args[0], f"{key}[{i}]", meta) for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{key}: expected {len(args)} values, got {len(value)}")
        return tuple(_convert(v, t, f"{key}[{i}]", meta) for i, (v, t) in enumerate(zip(value, args)))
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
        return value
    if tp in (int, float):
        return _number(value, tp, key, meta)
    if tp is str:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return str(value)
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    raise ConfigError(f"{key}: unsupported type")  # pragma: no cover


def all_keys(cls=Config, prefix="") -> list[str]:
    """Every dotted key of the schema (every registered algorithm's, too)."""
    out = []
    for name, (tp, _) in _fields(cls).items():
        out.append(prefix + name)
        if isinstance(tp, type) and issubclass(tp, AlgorithmConfig):
            for entry in ALGORITHMS.values():
                out += all_keys(entry.config, prefix + name + ".")
        elif dataclasses.is_dataclass(tp):
            out += all_keys(tp, prefix + name + ".")
    return sorted(set(out))


def _build(cls, raw: dict, prefix: str = "", base=None):
    """``cls`` from the mapping ``raw``; keys it lacks from ``base`` (an instance
    of ``cls``) or else from the class's defaults."""
    fields = _fields(cls)
    kwargs = {}
    for k, v in raw.items():
        full = prefix + str(k)
        if k not in fields:
            close = difflib.get_close_matches(full, all_keys(), n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(f"unknown key {full!r}{hint}")
        tp, f = fields[k]
        default = getattr(base, k) if base is not None else (
            f.default if f.default is not dataclasses.MISSING else None)
        kwargs[k] = _convert(v, tp, full, f.metadata, default)
    for group in getattr(cls, "ALTERNATIVES", ()):  # one of them given: the others off
        given = [k for k in group if k in raw]
        if len(given) == 1:
            kwargs.update({k: fields[k][1].default for k in group if k != given[0]})
    return dataclasses.replace(base, **kwargs) if base is not None else cls(**kwargs)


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


def _paths(raw: dict, base: Path) -> dict:
    """``reference.files`` (and a robot given as a path) resolved against ``base``,
    with ``~`` and environment variables expanded; names like ``cmu:35_01``
    and built-in robots stay as they are."""
    ref = raw.get("reference")
    if isinstance(ref, dict) and isinstance(ref.get("files"), list):
        ref["files"] = [_path(f, base) for f in ref["files"]]
    if isinstance(raw.get("robot"), str):
        raw["robot"] = _path(raw["robot"], base, must_exist=True)
    return raw


def _path(f, base: Path, must_exist: bool = False):
    if not isinstance(f, str) or ":" in f.split("/")[0]:
        return f  # a name (cmu:35_01, menagerie:...) or not a string (the loader says)
    p = Path(os.path.expandvars(f)).expanduser()
    if p.is_absolute():
        return str(p)
    q = base / p
    if must_exist and not q.exists():
        return f  # a built-in name
    return str(q.resolve())


def config_from_dict(raw: dict, where: str | None = None, overrides=(),
                     base: Path | None = None) -> Config:
    """A validated :class:`Config` from plain data; relative paths in ``raw``
    resolve against ``base`` and those in ``overrides`` against the working folder."""
    raw = _paths(dict(raw or {}), base or Path.cwd())
    try:
        over = _paths(apply_overrides({}, overrides), Path.cwd())
        raw = _merge(raw, over)
        return validate(_build(Config, raw))
    except ConfigError as e:
        where = _culprit(str(e), overrides) or where
        if where:
            raise ConfigError(str(e), where) from None
        raise


def _culprit(message: str, overrides) -> str | None:
    """The ``--set key=value`` that a validation message is about, if one is: the
    message's key (``"population: ..."``, ``"unknown key 'a.b'"``) equals an
    override's key or one holds the other (``--set controller={...}``)."""
    if message.startswith("unknown key "):
        key = message[len("unknown key "):].split("'")[1] if "'" in message else ""
    else:
        key = message.split(":", 1)[0]
    for item in overrides or ():
        k = item.split("=", 1)[0].strip()
        if key and (key == k or key.startswith(k + ".") or k.startswith(key + ".")):
            return f"--set {item}"
    return None


def _merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def load_config(path: str | os.PathLike, overrides=(), defaults: dict | None = None) -> Config:
    """Read, override and validate a config file (reference paths made absolute);
    ``defaults`` (nested plain data) fills keys the file lacks."""
    path = Path(path)
    raw = read_yaml_mapping(path, ConfigError, "config")
    if defaults:
        raw = _merge(copy.deepcopy(defaults), raw)
    return config_from_dict(raw, str(path), overrides, base=path.parent)


#: Keys a run folder's ``config.yaml`` may lack because gaitevo added them after
#: the run was written, with the value such runs were made with (a resolved
#: config holds every key of its day, and a key added later had its first
#: default then). ``NSGA2_RUN_FOLDER_DEFAULTS`` is the same for the keys of an
#: ``nsga2`` algorithm section.
RUN_FOLDER_DEFAULTS = {"controller": {"heading": False, "velocity": False, "symmetric": False},
                       "episode": {"trials": 1, "aggregate": "mean", "nominal_trial": False,
                                   "perturb": {k: list(v) if isinstance(v, tuple) else v for k, v
                                               in dataclasses.asdict(PerturbConfig()).items()}},
                       "curriculum": {"start_s": None, "perturb_start": 1.0},
                       "stop_at_walker": False, "export": False, "walker_worlds": 0,
                       "walker_candidates": 4, "walker_apart": False, "walker_strength": "full",
                       "physics": {"feet_contact": False}}
NSGA2_RUN_FOLDER_DEFAULTS = {"es": "none", "reevaluate": False, "reevaluate_top": 0}


def load_run_config(path: str | os.PathLike) -> Config:
    """A run folder's resolved ``config.yaml``: keys added since it was written
    take the value the run was made with (:data:`RUN_FOLDER_DEFAULTS`)."""
    raw = read_yaml_mapping(Path(path), ConfigError, "config")
    algo = raw.get("algorithm")
    defaults = copy.deepcopy(RUN_FOLDER_DEFAULTS)
    if isinstance(algo, dict) and algo.get("name", "nsga2") == "nsga2":
        defaults["algorithm"] = dict(NSGA2_RUN_FOLDER_DEFAULTS)
    return load_config(path, defaults=defaults)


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

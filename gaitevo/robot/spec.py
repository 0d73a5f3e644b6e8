"""Robots: an MJCF plus a robot YAML (joint map and what gaitevo reads), by name or path.

``load_robot(robot)`` takes

* a built-in name: a folder ``gaitevo/robot/<name>/`` holding ``robot.yaml``
  (and, for robots of our own, the MJCF), in the MuJoCo Playground manner;
* a robot YAML path (its ``mjcf`` relative to it);
* an MJCF path (``scene.xml``): the robot YAML is ``<stem>.gaitevo.yaml``
  beside it, or the built-in one whose ``model_names`` holds the MJCF's model
  name (``robotis_op3`` for ROBOTIS OP3), or ``joint_map`` names one;
* ``menagerie:NAME`` (``NAME``'s default scene, from the ``mujoco-menagerie``
  package and its cache), with the built-in YAML that names it;
* ``data:REL/PATH``: an MJCF or robot YAML below a data folder
  (:mod:`gaitevo.mocap.data`), as a run folder names the workspace's robots.

Adding a robot is one folder with a ``robot.yaml``. Its keys: ``name``,
``mjcf``, ``model_names``, ``root_body``, ``torso_body``, ``imu`` (sensor names
of ``quat``, ``gyro``, ``accelerometer``, or ``{site: NAME}``: gaitevo adds the three
at that site), ``feet`` and ``foot_touch``
(``left``/``right`` bodies and touch sensors; ``foot_touch: auto`` adds touch
sensors fitted to each foot's contact geoms), ``leg_length_m`` (hip to ankle,
for Froude scaling), ``joint_range_deg`` (where the MJCF has no ranges; with
its source), ``visual_proxies`` (capsules drawn between bodies where the MJCF
has no visual geometry), ``gains`` (position-actuator gains in place of the
MJCF's: ``{joint glob: {kp: N m/rad, kv: N m s/rad}}``, with ``gains_source``
saying how they were chosen), ``timestep_s`` (the physics step, in place of the
MJCF's; the config's ``physics.timestep_s`` wins) and ``joint_map``
(:mod:`gaitevo.robot.joint_map`).
"""

from __future__ import annotations

import dataclasses
import functools
import re
from pathlib import Path

import numpy as np

from gaitevo.errors import ConfigError, InputFormatError
from gaitevo.yamlio import read_yaml_mapping
from gaitevo.robot.joint_map import CHANNELS, JointMapEntry

HERE = Path(__file__).parent
NEED = ("name", "root_body", "torso_body", "imu", "feet", "foot_touch", "leg_length_m",
        "joint_map")
OPTIONAL = ("mjcf", "model_names", "joint_range_deg", "visual_proxies", "joint_range_source",
            "description", "stance_knee_rad", "stance_lean_rad", "gains", "gains_source",
            "timestep_s")

#: The sensors gaitevo adds at ``imu: {site: NAME}`` (a model without IMU sensors).
IMU_SENSORS = {"quat": "gaitevo_imu_quat", "gyro": "gaitevo_imu_gyro",
               "accelerometer": "gaitevo_imu_acc"}


def builtin() -> dict[str, Path]:
    """Built-in robots: name -> robot YAML (every folder here with a ``robot.yaml``)."""
    return {p.parent.name: p for p in sorted(HERE.glob("*/robot.yaml"))}


@dataclasses.dataclass(frozen=True)
class RobotSpec:
    """Everything gaitevo reads about a robot. Angles in radians, lengths in metres."""

    name: str
    mjcf_path: Path
    root_body: str
    torso_body: str
    imu: dict[str, str]
    feet: tuple[str, str]  # (left, right) bodies
    foot_touch: tuple[str, str] | None  # (left, right) touch sensors; None: added (auto)
    leg_length_m: float
    joint_names: tuple[str, ...]  # actuated joints, in actuator order
    joint_lower: np.ndarray  # float[J]
    joint_upper: np.ndarray  # float[J]
    joint_map: dict[str, JointMapEntry]
    source: Path
    visual_proxies: bool = False
    range_from_yaml: bool = False  # joint ranges came from the YAML (the MJCF has none)
    stance_knee_rad: float = 0.0  # references bend the stance knee at least this much
    stance_lean_rad: float = 0.0  # and lean the body this much forward over the ankles
    gains: tuple = ()  # ((actuator index, kp, kv), ...) in place of the MJCF's
    timestep_s: float | None = None  # the physics step in place of the MJCF's

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def joint_index(self, names) -> np.ndarray:
        """Indices of ``names`` (robot joints, or channels of the joint map) in
        :attr:`joint_names`; ConfigError on an unknown one."""
        by_channel = {e.channel: j for j, e in self.joint_map.items() if e.channel}
        out = []
        for n in names:
            joint = n if n in self.joint_names else by_channel.get(n)
            if joint is None:
                raise ConfigError(f"robot {self.name!r} has no joint or channel {n!r}")
            out.append(self.joint_names.index(joint))
        return np.asarray(out, dtype=np.int32)

    def gait_joints(self) -> list[int]:
        """Indices of the leg joints a gait is compared on: those mapped from the
        channels of :data:`GAIT_CHANNELS` (hip pitch and roll, knee, ankle pitch
        and roll, both sides)."""
        return [j for j, n in enumerate(self.joint_names)
                if (e := self.joint_map.get(n)) is not None and e.channel
                and e.channel[2:] in GAIT_CHANNELS and e.channel[:2] in ("l_", "r_")]


#: The leg channels a gait is compared on (joint curves, the ``joints`` feature).
GAIT_CHANNELS = ("hip_pitch", "hip_roll", "knee", "ankle_pitch", "ankle_roll")


def _menagerie_xml(name: str) -> Path:
    """The default scene of Menagerie robot ``name`` (package ``mujoco-menagerie``)."""
    try:
        import mujoco_menagerie as mm
    except ImportError:
        raise ConfigError(f"menagerie:{name} needs the mujoco-menagerie package "
                          "(pip install mujoco-menagerie)") from None
    try:
        robot = mm.get(name)
        cache = mm.Cache()
        if cache.root is None and not cache.is_cached(robot):
            raise ConfigError(f"menagerie:{name} is not downloaded yet; with a network run "
                              f"'python -m mujoco_menagerie prefetch {name}', or set "
                              "MENAGERIE_ROOT to a mujoco_menagerie checkout")
        return robot.xml(None, cache)
    except mm.MenagerieError as e:
        raise ConfigError(f"menagerie:{name}: {str(e).splitlines()[0]}") from None


def _xml_model_name(path: Path) -> str:
    head = path.read_text(errors="replace")[:4096]
    m = re.search(r"<mujoco[^>]*\bmodel\s*=\s*\"([^\"]*)\"", head)
    return m.group(1) if m else ""


def _yaml_for_mjcf(mjcf: Path, joint_map: str | None) -> Path:
    if joint_map:
        p = builtin().get(joint_map) or Path(joint_map)
        if not Path(p).exists():
            raise ConfigError(f"joint map {joint_map!r}: not a built-in robot "
                              f"({', '.join(builtin())}) and no such file")
        return Path(p)
    beside = mjcf.with_name(mjcf.stem + ".gaitevo.yaml")
    if beside.exists():
        return beside
    names = {_xml_model_name(mjcf)}
    for inc in re.findall(r"<include\s+file=\"([^\"]+)\"", mjcf.read_text(errors="replace")):
        if (mjcf.parent / inc).exists():
            names.add(_xml_model_name(mjcf.parent / inc))
    for y in builtin().values():
        raw = read_yaml_mapping(y, InputFormatError, "robot file")
        if names & set(raw.get("model_names") or ()):
            return y
    raise ConfigError(f"robot {mjcf}: no joint map for model {sorted(names - {''})}; put one "
                      f"in {beside.name} beside it (see gaitevo/robot/qrio/robot.yaml)")


def resolve_robot(robot: str | Path, joint_map: str | None = None) -> tuple[Path, Path | None]:
    """``(robot YAML, MJCF or None: the YAML's own)`` for a robot name, path or
    ``menagerie:NAME``."""
    text = str(robot)
    if text in builtin():
        return builtin()[text], None
    if text.startswith("menagerie:"):
        name = text.split(":", 1)[1]
        xml = _menagerie_xml(name)
        for y in builtin().values():
            raw = read_yaml_mapping(y, InputFormatError, "robot file")
            if raw.get("mjcf") == text or name in (raw.get("model_names") or ()):
                return (Path(joint_map) if joint_map else y), xml
        return _yaml_for_mjcf(xml, joint_map), xml
    if text.startswith("data:"):
        from gaitevo.mocap.data import resolve_name
        try:
            text = str(resolve_name(text)[0])
        except InputFormatError as e:
            raise ConfigError(f"robot {e}") from None
    p = Path(text).expanduser()
    if not p.exists():
        raise ConfigError(f"unknown robot {text!r}: not one of {sorted(builtin())}, not "
                          "menagerie:NAME or data:PATH, and no such file")
    if p.suffix.lower() == ".xml":
        return _yaml_for_mjcf(p, joint_map), p
    return p, None


def _number(raw: dict, key: str, default: float, lo: float, hi: float, path: Path) -> float:
    v = raw.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo <= v <= hi:
        raise InputFormatError(f"{key}: expected a number in [{lo:g}, {hi:g}]", path)
    return float(v)


def _joint_map(raw: dict, names: list[str], path: Path) -> dict[str, JointMapEntry]:
    jmap = {}
    for joint, e in (raw.get("joint_map") or {}).items():
        if joint not in names:
            raise InputFormatError(f"joint_map names unknown joint {joint!r}", path)
        e = dict(e or {})
        ch = e.get("channel")
        if ch is not None and ch not in CHANNELS:
            raise InputFormatError(f"joint_map.{joint}: unknown channel {ch!r}", path)
        extra = set(e) - {"channel", "sign", "scale", "offset"}
        if extra:
            raise InputFormatError(f"joint_map.{joint}: unknown key {sorted(extra)[0]!r}", path)
        vals = {k: e.get(k, d) for k, d in (("sign", 1.0), ("scale", 1.0), ("offset", 0.0))}
        for k, v in vals.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
                raise InputFormatError(f"joint_map.{joint}.{k}: expected a finite number", path)
        jmap[joint] = JointMapEntry(channel=ch, **{k: float(v) for k, v in vals.items()})
    return jmap


def _ranges(model, raw: dict, names: list[str], path: Path):
    table = raw.get("joint_range_deg") or {}
    lo, hi = [], []
    for a in range(model.nu):
        j = model.actuator_trnid[a, 0]
        name = names[a]
        if name in table:
            r = table[name]
            if (not isinstance(r, (list, tuple)) or len(r) != 2
                    or not all(isinstance(x, (int, float)) and np.isfinite(x) for x in r)
                    or not r[0] < r[1]):
                raise InputFormatError(f"joint_range_deg.{name}: expected [lo, hi], lo < hi",
                                       path)
            lo.append(np.deg2rad(r[0]))
            hi.append(np.deg2rad(r[1]))
        elif model.jnt_limited[j]:
            lo.append(model.jnt_range[j, 0])
            hi.append(model.jnt_range[j, 1])
        else:
            raise InputFormatError(f"joint {name!r} has no range in the MJCF; give it in "
                                   "joint_range_deg", path)
    return np.array(lo), np.array(hi)


def _gains(raw: dict, names: list[str], path: Path) -> tuple:
    """``gains: {joint glob: {kp, kv}}`` -> ``((actuator, kp, kv), ...)``; the first
    glob a joint matches wins; every glob matches a joint."""
    import fnmatch
    table = raw.get("gains") or {}
    if not isinstance(table, dict):
        raise InputFormatError("gains: expected {joint glob: {kp: .., kv: ..}}", path)
    out, taken = [], set()
    for glob, g in table.items():
        if not isinstance(g, dict) or not set(g) <= {"kp", "kv"} or "kp" not in g:
            raise InputFormatError(f"gains.{glob}: expected {{kp: N m/rad, kv: N m s/rad}}",
                                   path)
        kp, kv = g["kp"], g.get("kv", 0.0)
        for k, v in (("kp", kp), ("kv", kv)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= 1e5:
                raise InputFormatError(f"gains.{glob}.{k}: expected a number in [0, 1e5]",
                                       path)
        hit = [a for a, n in enumerate(names) if fnmatch.fnmatchcase(n, str(glob))]
        if not hit:
            raise InputFormatError(f"gains.{glob}: matches no actuated joint", path)
        out += [(a, float(kp), float(kv)) for a in hit if a not in taken]
        taken.update(hit)
    return tuple(sorted(out))


@functools.lru_cache(maxsize=16)
def _load_spec(path: Path, mjcf_override: Path | None) -> RobotSpec:
    import mujoco
    raw = read_yaml_mapping(path, InputFormatError, "robot file")
    for k in NEED:
        if k not in raw:
            raise InputFormatError(f"robot file lacks key {k!r}", path)
    extra = sorted(set(raw) - set(NEED) - set(OPTIONAL))
    if extra:
        raise InputFormatError(f"unknown key {extra[0]!r} in a robot file", path)
    mjcf = mjcf_override
    if mjcf is None:
        src = raw.get("mjcf")
        if not src:
            raise InputFormatError("robot file names no mjcf; give the MJCF as --robot", path)
        mjcf = _menagerie_xml(src.split(":", 1)[1]) if str(src).startswith("menagerie:") \
            else (path.parent / src).resolve()
    try:
        model = mujoco.MjModel.from_xml_path(str(mjcf))
    except (ValueError, FileNotFoundError) as e:
        raise InputFormatError(f"MJCF does not load: {str(e).splitlines()[0]}", mjcf) from None
    names = []
    for a in range(model.nu):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            raise InputFormatError(f"actuator {a} does not drive a joint", mjcf)
        j = model.actuator_trnid[a, 0]
        if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            raise InputFormatError(f"actuator {a} drives a non-hinge joint", mjcf)
        names.append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j))
    lo, hi = _ranges(model, raw, names, path)
    leg = raw["leg_length_m"]
    if isinstance(leg, bool) or not isinstance(leg, (int, float)) or not 0.05 <= leg <= 2.0:
        raise InputFormatError("leg_length_m: expected a number in [0.05, 2] m", path)
    touch = raw["foot_touch"]
    touch = None if touch == "auto" else (touch["left"], touch["right"])
    imu = dict(raw["imu"])
    if "site" in imu:
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, str(imu["site"])) < 0:
            raise InputFormatError(f"imu.site: the MJCF has no site {imu['site']!r}", path)
        imu = {"site": str(imu["site"]), **IMU_SENSORS}
    gains = _gains(raw, names, path)
    ts = raw.get("timestep_s")
    if ts is not None:
        ts = _number(raw, "timestep_s", 0.0, 1e-4, 0.05, path)
    return RobotSpec(name=str(raw["name"]), mjcf_path=Path(mjcf), root_body=raw["root_body"],
                     torso_body=raw["torso_body"], imu=imu, gains=gains, timestep_s=ts,
                     feet=(raw["feet"]["left"], raw["feet"]["right"]), foot_touch=touch,
                     leg_length_m=float(leg), joint_names=tuple(names), joint_lower=lo,
                     joint_upper=hi, joint_map=_joint_map(raw, names, path), source=path,
                     visual_proxies=bool(raw.get("visual_proxies", False)),
                     range_from_yaml=bool(raw.get("joint_range_deg")),
                     stance_knee_rad=_number(raw, "stance_knee_rad", 0.0, 0.0, 1.5, path),
                     stance_lean_rad=_number(raw, "stance_lean_rad", 0.0, -0.3, 0.3, path))


def load_robot(robot: str | Path = "qrio", joint_map: str | None = None) -> RobotSpec:
    """The :class:`RobotSpec` of a built-in name, a robot YAML, an MJCF path or
    ``menagerie:NAME`` (see the module docstring)."""
    yaml_path, mjcf = resolve_robot(robot, joint_map)
    return _load_spec(Path(yaml_path).resolve(), None if mjcf is None else Path(mjcf).resolve())

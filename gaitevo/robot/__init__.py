"""The robot: an MJCF model plus a joint map, loaded into a :class:`RobotSpec`.

A robot is described by a YAML file (see ``assets/qrio.yaml``) naming its MJCF,
its root, torso, IMU sensors, feet and the joint map from anatomical channels
to its actuated joints. Every position actuator drives one hinge joint; the
actuator order is the joint order of every array gaitevo makes.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np

from gaitevo.errors import ConfigError, InputFormatError, read_yaml_mapping
from gaitevo.robot.joint_map import CHANNELS, JointMapEntry

ASSETS = Path(__file__).parent / "assets"
BUILTIN = {"qrio": ASSETS / "qrio.yaml"}


@dataclasses.dataclass(frozen=True)
class RobotSpec:
    """Everything gaitevo reads about a robot. Angles in radians, lengths in metres."""

    name: str
    mjcf_path: Path
    root_body: str
    torso_body: str
    imu: dict[str, str]
    feet: tuple[str, str]  # (left, right) bodies
    foot_touch: tuple[str, str]  # (left, right) touch sensors
    leg_length_m: float
    joint_names: tuple[str, ...]  # actuated joints, in actuator order
    joint_lower: np.ndarray  # float[J]
    joint_upper: np.ndarray  # float[J]
    joint_map: dict[str, JointMapEntry]
    source: Path

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def joint_index(self, names) -> np.ndarray:
        """Indices of ``names`` in :attr:`joint_names`; ConfigError on an unknown one."""
        out = []
        for n in names:
            if n not in self.joint_names:
                raise ConfigError(f"robot {self.name!r} has no joint {n!r}")
            out.append(self.joint_names.index(n))
        return np.asarray(out, dtype=np.int32)


def resolve_robot_path(robot: str | Path) -> Path:
    if str(robot) in BUILTIN:
        return BUILTIN[str(robot)]
    p = Path(robot)
    if not p.exists():
        raise ConfigError(f"unknown robot {str(robot)!r}: not one of {sorted(BUILTIN)} "
                          "and no such file")
    return p


@functools.lru_cache(maxsize=16)
def _load_spec(path: Path) -> RobotSpec:
    import mujoco
    raw = read_yaml_mapping(path, InputFormatError, "robot file")
    need = ("name", "mjcf", "root_body", "torso_body", "imu", "feet", "foot_touch",
            "leg_length_m", "joint_map")
    for k in need:
        if k not in raw:
            raise InputFormatError(f"robot file lacks key {k!r}", path)
    mjcf = (path.parent / raw["mjcf"]).resolve()
    try:
        model = mujoco.MjModel.from_xml_path(str(mjcf))
    except (ValueError, FileNotFoundError) as e:
        raise InputFormatError(f"MJCF does not load: {str(e).splitlines()[0]}", mjcf) from None
    names, lo, hi = [], [], []
    for a in range(model.nu):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            raise InputFormatError(f"actuator {a} does not drive a joint", mjcf)
        j = model.actuator_trnid[a, 0]
        if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            raise InputFormatError(f"actuator {a} drives a non-hinge joint", mjcf)
        names.append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j))
        lo.append(model.jnt_range[j, 0])
        hi.append(model.jnt_range[j, 1])
    jmap = {}
    for joint, e in (raw["joint_map"] or {}).items():
        if joint not in names:
            raise InputFormatError(f"joint_map names unknown joint {joint!r}", path)
        e = dict(e or {})
        ch = e.get("channel")
        if ch is not None and ch not in CHANNELS:
            raise InputFormatError(f"joint_map.{joint}: unknown channel {ch!r}", path)
        extra = set(e) - {"channel", "sign", "scale", "offset"}
        if extra:
            raise InputFormatError(f"joint_map.{joint}: unknown key {sorted(extra)[0]!r}", path)
        jmap[joint] = JointMapEntry(channel=ch, sign=float(e.get("sign", 1.0)),
                                    scale=float(e.get("scale", 1.0)),
                                    offset=float(e.get("offset", 0.0)))
    return RobotSpec(name=str(raw["name"]), mjcf_path=mjcf, root_body=raw["root_body"],
                     torso_body=raw["torso_body"], imu=dict(raw["imu"]),
                     feet=(raw["feet"]["left"], raw["feet"]["right"]),
                     foot_touch=(raw["foot_touch"]["left"], raw["foot_touch"]["right"]),
                     leg_length_m=float(raw["leg_length_m"]), joint_names=tuple(names),
                     joint_lower=np.array(lo), joint_upper=np.array(hi), joint_map=jmap,
                     source=path)


def load_robot(robot: str | Path = "qrio") -> RobotSpec:
    """The :class:`RobotSpec` of a built-in robot name or a robot YAML path."""
    return _load_spec(resolve_robot_path(robot).resolve())


def load_model(spec: RobotSpec, solver: str = "auto", iterations: int | None = None,
               ls_iterations: int | None = None, timestep_s: float | None = None):
    """Compile the robot's MJCF, with physics options set for the backend.

    Args:
      solver: ``"newton"``, ``"cg"`` or ``"auto"`` (CG when JAX has no GPU:
        on a 2-core CPU, MJX's Newton solver can freeze inside LAPACK Cholesky
        at batch >= 64 with jax 0.10.2; CG calls no LAPACK).

    Returns:
      ``mujoco.MjModel``.
    """
    import mujoco
    model = mujoco.MjModel.from_xml_path(str(spec.mjcf_path))
    solver = resolve_solver(solver)
    model.opt.solver = {"newton": mujoco.mjtSolver.mjSOL_NEWTON,
                        "cg": mujoco.mjtSolver.mjSOL_CG}[solver]
    if iterations is not None:
        model.opt.iterations = iterations
    if ls_iterations is not None:
        model.opt.ls_iterations = ls_iterations
    if timestep_s is not None:
        model.opt.timestep = timestep_s
    # A blow-up must show as NaN (and so as a fall), not as a silent reset.
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
    return model


def resolve_solver(solver: str, backend: str | None = None) -> str:
    """The constraint solver ``"auto"`` stands for: Newton, except for MJX on a
    machine without GPU (CG: MJX's Newton can freeze in LAPACK Cholesky on
    small CPUs). Native MuJoCo always gets Newton, so ``evaluate --native`` on
    a laptop re-simulates a GPU run with the solver it was evolved with.
    ``backend=None`` (not known yet): CG without a GPU."""
    if solver != "auto":
        return solver
    if backend == "native":
        return "newton"
    return "newton" if _has_gpu() else "cg"


def _has_gpu() -> bool:
    try:
        import jax
        return any(d.platform == "gpu" for d in jax.devices())
    except Exception:  # pragma: no cover - no jax backend at all
        return False

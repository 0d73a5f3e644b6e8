"""What both backends simulate: robot, model, reference and episode, resolved once."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from gaitevo.objectives import EpisodeContext
from gaitevo.policy import PolicyConfig, n_obs, n_params
from gaitevo.policy.mlp import layer_sizes
from gaitevo.reference.arrays import Reference
from gaitevo.robot import PhysicsConfig, RobotSpec, load_model
from gaitevo.rollout.backends import auto_solver
from gaitevo.rollout.layout import ModelLayout, initial_qpos
from gaitevo.rollout.logic import EpisodeConfig


def reference_steps(n_steps: int, phase_rate: float) -> int:
    """Reference steps an episode of ``n_steps`` control steps reads: all of them,
    or with a phase-rate output (bound ``phase_rate``) as many as its fastest gait
    reaches, ``n_steps * (1 + phase_rate)``, and two more to interpolate past."""
    if phase_rate <= 0:
        return n_steps
    return int(math.ceil(n_steps * (1 + phase_rate))) + 2


@dataclasses.dataclass(frozen=True)
class Problem:
    """Static description of one evaluation problem (no per-individual state).

    Attributes:
      n_steps: control steps of a full episode. substeps: physics steps per control step.
      corrected: ``int[K]`` joint indices the controller corrects.
      qpos0: ``float[nq]`` start state (reference's first pose, feet on the floor).
      ctrl_lo, ctrl_hi: ``float[J]`` actuator control ranges, rad.
      mjx_impl: the MJX implementation the mjx backend uses (``physics.impl``).
      ref_x: ``float[n_steps]`` the reference's expected forward root travel
        after each control step, m.
    """

    spec: RobotSpec
    model: mujoco.MjModel
    layout: ModelLayout
    reference: Reference
    episode: EpisodeConfig
    policy: PolicyConfig
    n_steps: int
    substeps: int
    corrected: np.ndarray
    qpos0: np.ndarray
    ctrl_lo: np.ndarray
    ctrl_hi: np.ndarray
    n_obs: int
    n_params: int
    context: EpisodeContext
    ref_x: np.ndarray
    mjx_impl: str = "jax"
    human_targets: bool = False  # an objective reads the human's angles (Tables.q_human)
    gait_joints: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, int))
    ramp_steps: int = 0  # the reference's ramp-in, control steps (left out of the gait)
    #: ``(share, h0)``: the curriculum's stride, ``share`` of the reference's at a
    #: horizon of ``h0`` control steps, growing to all of it at the full episode
    #: (:func:`gaitevo.rollout.step.stride_share`); ``()``: the full stride always
    stride_ramp: tuple = ()
    #: a sweep's batch of several references (:func:`stack_problems`): each
    #: member's own problem, this one the first's; ``()``: one reference
    members: tuple = ()
    #: a symmetric controller's searched weights to the network's
    #: (:class:`gaitevo.policy.symmetry.Expansion`); None: the network's own
    expansion: object = None

    @property
    def param_sizes(self) -> list:
        """The searched network's layer sizes (``n_params`` weights)."""
        if self.expansion is not None:
            return list(self.expansion.sizes)
        return layer_sizes(self.policy, self.n_obs)

    @property
    def dt(self) -> float:
        return self.reference.control_dt

    @property
    def episode_s(self) -> float:
        return self.n_steps * self.dt

    @property
    def draw_sizes(self) -> tuple[int, int, int, float]:
        """What :func:`gaitevo.rollout.perturb.draw` needs of the problem: joints,
        bodies, actuators and the episode's length (s)."""
        return len(self.layout.qpos_joint), self.model.nbody, self.model.nu, self.episode_s

    @property
    def ref_steps(self) -> int:
        """Reference steps an episode may read: ``n_steps``, or with a phase-rate
        output as many as its fastest gait reaches (and the reference holds)."""
        return min(self.reference.arrays.q.shape[0],
                   reference_steps(self.n_steps, self.policy.phase_rate))

    @property
    def pace_x(self) -> np.ndarray:
        """``float[n_steps]``: ``(1 - max_lag_frac) * ref_x``; the lag that
        :func:`fallen` compares with ``max_lag_m`` is ``pace_x[t]`` minus the
        root's forward travel."""
        return self.episode.fall.pace_x(self.ref_x)


#: what :func:`stack_problems` lets differ between its problems: the reference and
#: what is made of it (each member reads its own tables; the rest is one batch's)
PER_REFERENCE = ("reference", "qpos0", "context", "ref_x", "ramp_steps")


def stack_problems(problems) -> Problem:
    """One problem for the episodes of several references on one robot (a sweep's
    members of other captures, one batch): the first problem, with ``members``
    holding all of them; each episode then names its member
    (:class:`gaitevo.rollout.step.Tables` stacks their tables). One problem is
    itself. The problems must be the same but for :data:`PER_REFERENCE`, with
    references of the same shape; refused otherwise (a ValueError naming what
    differs)."""
    problems = tuple(problems)
    if len(problems) == 1:
        return problems[0]
    first = problems[0]
    for i, pb in enumerate(problems[1:], 1):
        for f in dataclasses.fields(Problem):
            if f.name in PER_REFERENCE + ("model", "layout", "members", "expansion"):
                continue
            a, b = getattr(first, f.name), getattr(pb, f.name)
            same = np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b
            if not same:
                raise ValueError(f"member {i}: its {f.name} differs from member 0's: "
                                 "one batch takes one robot, episode and controller")
        if (pb.dt, pb.ref_steps, pb.reference.arrays.q.shape[1:]) != \
                (first.dt, first.ref_steps, first.reference.arrays.q.shape[1:]):
            raise ValueError(f"member {i}: its reference has other shapes than member 0's")
        if (pb.reference.human_cycle is None) != (first.reference.human_cycle is None):
            raise ValueError(f"member {i}: one reference knows the human's gait, the other "
                             "not")
    return dataclasses.replace(first, members=problems)


def robot_mass(model) -> float:
    """The robot's whole mass, kg (every body of the model, unperturbed): what a push
    given as a velocity change (``push_dv_mps``) is scaled by."""
    return float(np.sum(model.body_mass))


def make_problem(spec: RobotSpec, reference: Reference, episode: EpisodeConfig = EpisodeConfig(),
                 policy: PolicyConfig = PolicyConfig(), physics: PhysicsConfig = PhysicsConfig(),
                 backend: str | None = None, human_targets: bool = False) -> Problem:
    """Resolve everything an episode needs; ``backend`` decides ``solver: auto``;
    ``human_targets``: keep the human's angles per step (the ``human`` objective).
    The problem's ``episode.perturb`` has its pushes in newtons for this robot
    (:meth:`PerturbConfig.in_newtons` of :func:`robot_mass`)."""
    from gaitevo.errors import ConfigError
    if human_targets and reference.human_cycle is None:
        raise ConfigError("objectives: 'human' needs the human's gait cycle, which this "
                          "reference file does not hold (written by an older gaitevo): build "
                          "it again from its capture")
    if tuple(reference.joint_names) != spec.joint_names:
        raise ConfigError(f"reference was made for joints of {reference.meta.get('robot')!r}, "
                          f"not robot {spec.name!r}")
    model = load_model(spec, physics, auto_solver(backend))
    mass_kg = robot_mass(model)
    episode = dataclasses.replace(episode, perturb=episode.perturb.in_newtons(mass_kg))
    layout = ModelLayout.build(spec, model)
    dt = reference.control_dt
    substeps = int(round(dt / model.opt.timestep))
    if substeps < 1 or abs(substeps * model.opt.timestep - dt) > 1e-6:
        raise ConfigError(f"control period {dt:g} s is not a multiple of the physics timestep "
                          f"{model.opt.timestep:g} s")
    n_steps = int(round(episode.duration_s / dt))
    if not 1 <= n_steps <= reference.n_steps:
        raise ConfigError(f"episode.duration_s: {episode.duration_s:g} s is outside the "
                          f"reference's {reference.n_steps * dt:g} s")
    corrected = spec.joint_index(policy.joints)
    from gaitevo.objectives.gait import parse_target
    try:
        target = parse_target(reference.meta.get("human_gait"))
    except ValueError as e:
        raise ConfigError(str(e)) from None
    k = n_obs(len(corrected), policy.joint_errors, policy.heading, policy.velocity,
              policy.phase_velocity)
    ctx = EpisodeContext(n_steps=n_steps, dt_s=dt,
                         reference_distance_m=reference.distance_m(n_steps),
                         max_delta_rad=policy.max_delta_rad,
                         stride_s=reference.stride_s, leg_m=spec.leg_length_m,
                         gait_target=target if reference.human_cycle is not None or target is None
                         else tuple(t for t in target if t[0] != "joints"),
                         human_joints=reference.human_cycle is not None)
    qpos0 = initial_qpos(model, layout, reference.arrays.q[0])
    ex = symmetric_expansion(spec, model, layout, qpos0, corrected, policy, k) \
        if policy.symmetric else None
    return Problem(spec=spec, model=model, layout=layout, reference=reference, episode=episode,
                   policy=policy, n_steps=n_steps, substeps=substeps, corrected=corrected,
                   qpos0=qpos0, expansion=ex,
                   ctrl_lo=model.actuator_ctrlrange[:, 0].copy(),
                   ctrl_hi=model.actuator_ctrlrange[:, 1].copy(), n_obs=k,
                   n_params=ex.n_theta if ex is not None else n_params(policy, k),
                   context=ctx,
                   ref_x=reference.travel_m(n_steps),
                   mjx_impl=physics.impl, human_targets=human_targets,
                   gait_joints=np.array(spec.gait_joints(), int),
                   ramp_steps=min(int(round(float(reference.meta.get("ramp_in_s", 0.0)) / dt)),
                                  reference.n_steps))  # an int32 on a device


def symmetric_expansion(spec: RobotSpec, model, layout: ModelLayout, qpos0, corrected,
                        policy: PolicyConfig, n_obs_: int):
    """The :class:`~gaitevo.policy.symmetry.Expansion` of ``controller.symmetric`` on this
    robot: its joints' mirror (from the MJCF's axes) and its IMU, whose axes must be the
    robot's forward, left and up (a ConfigError naming ``controller.symmetric`` else)."""
    from gaitevo.errors import ConfigError
    from gaitevo.policy import symmetry
    from gaitevo.reference.build import mirror_map
    partner, sign = mirror_map(spec, model)
    try:
        twin, jsign = symmetry.joint_twins(corrected, partner, sign, spec.joint_names)
    except ValueError as e:
        raise ConfigError(f"controller.symmetric: {e} (controller.joints)") from None
    data = mujoco.MjData(model)
    data.qpos[:] = qpos0
    mujoco.mj_kinematics(model, data)
    P = np.diag([1.0, -1.0, 1.0])
    for name in (spec.imu["quat"], spec.imu["gyro"]):
        sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
        R = data.site_xmat[model.sensor_objid[sid]].reshape(3, 3)
        if model.sensor_objtype[sid] != mujoco.mjtObj.mjOBJ_SITE or \
                np.abs(R.T @ P @ R - P).max() > 0.05:
            raise ConfigError(f"controller.symmetric: the robot's IMU ({name}) is not on a "
                              "site whose axes are its forward, left and up, so its "
                              "readings cannot be mirrored")
    src, osign = symmetry.obs_mirror(len(corrected), twin, jsign, policy.joint_errors,
                                     policy.heading, policy.velocity, policy.phase_velocity)
    return symmetry.expansion(tuple(policy.hidden), n_obs_, src, osign, twin, jsign,
                              policy.phase_rate > 0)

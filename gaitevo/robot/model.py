"""Compile a robot's MJCF for gaitevo: physics options, touch sensors, visuals, ranges.

:func:`load_model` edits the MJCF through ``mujoco.MjSpec`` (the file itself is
never changed): the solver and its iterations from :class:`PhysicsConfig`;
auto-reset off (a blow-up must show as NaN, and so as a fall); actuator control
ranges set to the joint ranges where those come from the robot YAML; touch
sensors on boxes fitted to each foot's contact geoms (``foot_touch: auto``);
with ``physics.feet_contact``, a contact pair between the feet where none is;
and, with ``visual_proxies``, thin capsules from each body to its children so
that a model without visual geometry shows in videos (no mass, no contacts).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from gaitevo.robot.spec import RobotSpec
from gaitevo.schema import param, require

AUTO_TOUCH = ("gaitevo_l_touch", "gaitevo_r_touch")
VELOCIMETER = "gaitevo_velocimeter"
SOLVERS = ("auto", "newton", "cg")


@dataclasses.dataclass(frozen=True)
class PhysicsConfig:
    """MuJoCo settings (config ``physics``); null keeps the MJCF's value.

    Newton at 4 iterations and 8 line-search steps by default: there MJX (float32)
    and MuJoCo's C (float64) agree on a walker for 20 s, and evolution finds
    walkers far sooner than at the looser settings MJX models often ship with (2/6
    or 1/5), whose contact forces change from one step's solve to the next."""

    solver: str = param("auto", "", "auto (Newton; CG for MJX without a GPU), newton or cg")
    iterations: int | None = param(4, "", "constraint solver iterations (null: the MJCF's)",
                                   max_value=1000)
    ls_iterations: int | None = param(8, "", "line-search iterations (null: the MJCF's)",
                                      max_value=1000)
    timestep_s: float | None = param(None, "s", "physics step (the control period must be a "
                                     "multiple of it)")
    impl: str = param("jax", "", "MJX implementation: jax (MJX-JAX, any device) or warp "
                      "(MuJoCo Warp, NVIDIA GPUs, about 2x faster a step there; needs warp-lang: "
                      "pip install 'gaitevo[gpu]')")
    feet_contact: bool = param(True, "", "the two feet collide (one contact pair of each "
                               "foot's largest geom) where the robot's model lets them pass "
                               "through each other, as the QRIO's does (false: gaitevo 0.4's "
                               "world, where they may)")

    def check(self):
        require(self.solver in SOLVERS, "solver", "auto, newton or cg")
        for k in ("iterations", "ls_iterations"):
            v = getattr(self, k)
            require(v is None or 1 <= v <= 1000, k, "must be an integer in [1, 1000] (or null)")
        t = self.timestep_s
        require(t is None or 1e-4 <= t <= 0.05, "timestep_s", "must be in [1e-4, 0.05] s")
        require(self.impl in ("jax", "warp"), "impl", "jax or warp")


def touch_sensors(spec: RobotSpec) -> tuple[str, str]:
    return spec.foot_touch or AUTO_TOUCH


def _contact_geoms(mspec, body):
    """Geoms of ``body`` and its descendants that can touch the floor (by their
    contact bits or an explicit contact pair)."""
    paired = {n for p in mspec.pairs for n in (p.geomname1, p.geomname2)}
    out = [g for g in body.geoms if g.contype or g.conaffinity or g.name in paired]
    for child in body.bodies:
        out += _contact_geoms(mspec, child)
    return out


def _add_touch(mspec, spec: RobotSpec):
    import mujoco
    box, ball = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_SPHERE
    for side, body_name, sensor in zip("lr", spec.feet, AUTO_TOUCH):
        body = mspec.body(body_name)
        geoms = [g for g in _contact_geoms(mspec, body) if g.type in (box, ball)]
        if not geoms:
            raise ValueError(f"foot {body_name!r} has no box or sphere contact geoms for "
                             "foot_touch: auto")
        half = [np.asarray(g.size) if g.type == box else np.full(3, g.size[0]) for g in geoms]
        lo = np.min([np.asarray(g.pos) - h for g, h in zip(geoms, half)], axis=0)
        hi = np.max([np.asarray(g.pos) + h for g, h in zip(geoms, half)], axis=0)
        lo -= 0.003  # margin: contacts on the boxes' faces lie inside
        hi += 0.003
        body.add_site(name=f"gaitevo_{side}_sole", type=mujoco.mjtGeom.mjGEOM_BOX,
                      pos=(lo + hi) / 2, size=(hi - lo) / 2, group=5)
        mspec.add_sensor(type=mujoco.mjtSensor.mjSENS_TOUCH, objtype=mujoco.mjtObj.mjOBJ_SITE,
                         objname=f"gaitevo_{side}_sole", name=sensor)


def _add_imu(mspec, spec: RobotSpec):
    """``imu: {site: NAME}``: a frame quaternion, gyro and accelerometer at that site."""
    import mujoco
    S = mujoco.mjtSensor
    for kind, typ in (("quat", S.mjSENS_FRAMEQUAT), ("gyro", S.mjSENS_GYRO),
                      ("accelerometer", S.mjSENS_ACCELEROMETER)):
        mspec.add_sensor(type=typ, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=spec.imu["site"],
                         name=spec.imu[kind])


def _set_gains(mspec, spec: RobotSpec):
    """The robot YAML's ``gains``: each listed position actuator's kp and kv."""
    acts = list(mspec.actuators)
    for a, kp, kv in spec.gains:
        act = acts[a]
        act.gainprm[0] = kp
        act.biasprm[1], act.biasprm[2] = -kp, -kv


def _add_velocimeter(mspec, spec: RobotSpec):
    """A velocimeter at the IMU's site (the site its gyro reads), for
    ``controller.velocity``; sensors take no part in the dynamics."""
    import mujoco
    gyro = next((s for s in mspec.sensors if s.name == spec.imu["gyro"]), None)
    if gyro is None or gyro.objtype != mujoco.mjtObj.mjOBJ_SITE:
        raise ValueError(f"IMU gyro {spec.imu['gyro']!r} is not a site sensor")
    mspec.add_sensor(type=mujoco.mjtSensor.mjSENS_VELOCIMETER, objtype=mujoco.mjtObj.mjOBJ_SITE,
                     objname=gyro.objname, name=VELOCIMETER)


def _geom_volume(g) -> float:
    import mujoco
    T, a = mujoco.mjtGeom, np.asarray(g.size, dtype=float)
    if g.type == T.mjGEOM_BOX:
        return float(8 * a[0] * a[1] * a[2])
    if g.type == T.mjGEOM_SPHERE:
        return float(4 / 3 * np.pi * a[0] ** 3)
    if g.type in (T.mjGEOM_CAPSULE, T.mjGEOM_CYLINDER, T.mjGEOM_ELLIPSOID):
        return float(np.pi * a[0] ** 2 * 2 * a[1])
    return 0.0  # meshes and planes: not a foot's sole here


def _add_feet_contact(mspec, spec: RobotSpec):
    """One contact pair between the feet's largest geoms (box, sphere, capsule,
    cylinder or ellipsoid), unless they already collide (:func:`feet_collide`)."""
    if feet_collide(mspec.compile(), spec):
        return
    feet = []
    for i, name in enumerate(spec.feet):
        geoms = [g for g in mspec.body(name).geoms if _geom_volume(g) > 0]
        if not geoms:
            raise ValueError(f"foot body {name!r} has no primitive geom to collide")
        g = max(geoms, key=_geom_volume)
        g.name = g.name or f"gaitevo_foot_{'lr'[i]}"
        feet.append(g.name)
    mspec.add_pair(geomname1=feet[0], geomname2=feet[1], condim=3,
                   friction=[0.5, 0.5, 0.005, 0.0001, 0.0001])


def feet_collide(model, spec: RobotSpec) -> bool:
    """Whether a geom of the left foot can touch one of the right in ``model``: by a
    contact pair or by their contype and conaffinity."""
    import mujoco
    feet = [model.body(n).id for n in spec.feet]
    side = {g: feet.index(b) for g, b in enumerate(model.geom_bodyid) if b in feet}
    for i in range(model.npair):
        a, b = model.pair_geom1[i], model.pair_geom2[i]
        if a in side and b in side and side[a] != side[b]:
            return True
    left = [g for g, f in side.items() if f == 0]
    right = [g for g, f in side.items() if f == 1]
    ct, ca = model.geom_contype, model.geom_conaffinity
    return any(ct[a] & ca[b] or ct[b] & ca[a] for a in left for b in right) and \
        not model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT


def _add_proxies(mspec):
    import mujoco

    def walk(body):
        for child in body.bodies:
            end = np.asarray(child.pos, dtype=float)
            if np.linalg.norm(end) > 1e-3:
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, *end],
                              size=[0.012, 0, 0], contype=0, conaffinity=0, group=1, mass=0,
                              rgba=[0.55, 0.6, 0.7, 1])
            walk(child)

    for top in mspec.worldbody.bodies:
        walk(top)


def load_model(spec: RobotSpec, physics: PhysicsConfig = PhysicsConfig(),
               auto_solver: str | None = None, texture_px: int | None = None):
    """The robot's ``mujoco.MjModel`` with gaitevo's edits (module docstring);
    ``auto_solver``: what ``solver: auto`` means (:func:`resolve_solver`);
    ``texture_px``: built-in textures (a skybox, a checker floor) made at most this
    many pixels a side (a compiled model to ship: an 800 px skybox alone is 11 MB;
    the physics is the same)."""
    import mujoco
    mspec = mujoco.MjSpec.from_file(str(spec.mjcf_path))
    if texture_px:
        for tex in mspec.textures:
            if tex.builtin != mujoco.mjtBuiltin.mjBUILTIN_NONE:
                tex.width, tex.height = min(tex.width, texture_px), min(tex.height, texture_px)
    if spec.foot_touch is None:
        _add_touch(mspec, spec)
    if "site" in spec.imu:
        _add_imu(mspec, spec)
    _set_gains(mspec, spec)
    _add_velocimeter(mspec, spec)
    if spec.visual_proxies:
        _add_proxies(mspec)
    if physics.feet_contact:
        _add_feet_contact(mspec, spec)
    model = mspec.compile()
    model.opt.solver = {"newton": mujoco.mjtSolver.mjSOL_NEWTON,
                        "cg": mujoco.mjtSolver.mjSOL_CG}[resolve_solver(physics.solver, auto_solver)]
    if physics.iterations is not None:
        model.opt.iterations = physics.iterations
    if physics.ls_iterations is not None:
        model.opt.ls_iterations = physics.ls_iterations
    if spec.timestep_s is not None:
        model.opt.timestep = spec.timestep_s
    if physics.timestep_s is not None:
        model.opt.timestep = physics.timestep_s
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_AUTORESET
    if spec.range_from_yaml:
        model.actuator_ctrlrange[:] = np.stack([spec.joint_lower, spec.joint_upper], axis=1)
        model.actuator_ctrllimited[:] = 1
    return model


def resolve_solver(solver: str, auto: str | None = None) -> str:
    """The constraint solver ``solver`` stands for: ``auto`` is the backend's
    choice (``auto``, from :meth:`auto_solver` of a backend class), or, with
    none given, Newton on a machine with a GPU and CG without one (MJX's
    Newton can freeze in LAPACK Cholesky on small CPUs)."""
    if solver != "auto":
        return solver
    return auto or ("newton" if _has_gpu() else "cg")


def _has_gpu() -> bool:
    try:
        import jax
        return any(d.platform == "gpu" for d in jax.devices())
    except Exception:  # pragma: no cover - no jax backend at all
        return False

r"""Build looped, fixed-length reference arrays for a robot.

Pipeline: kinematics -> anatomical channels -> joint map -> one gait cycle
(stride found by autocorrelation, starting at a left heel strike, made
periodic by removing the start/end mismatch linearly over the cycle) ->
time-scaled and looped to the episode length at the control rate -> clipped
to the robot's joint limits.

Time scaling keeps the Froude number :math:`v^2/(g L)` of the human gait:
with leg lengths :math:`L_r` (robot) and :math:`L_h` (human), robot time is
:math:`\tau = s\,t` with :math:`s = \sqrt{L_r/L_h}/\text{speed}`, stride
lengths scale by :math:`L_r/L_h` and speeds by :math:`(L_r/L_h)/s`.

An optional ramp-in (``ramp_in_s``) blends from a symmetric stance pose
(:func:`stance_pose`, both feet flat) into the full gait with a smoothstep, so an
episode can start at rest.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from gaitevo.mocap.kinematics import Kinematics
from gaitevo.reference.arrays import Reference, ReferenceArrays, sha256_file
from gaitevo.reference.options import ReferenceOptions
from gaitevo.reference.gait import flat_feet, foot_contacts, heel_strikes, stride_period
from gaitevo.reference.human import human_gait_meta, walk_of
from gaitevo.reference.retarget import apply_joint_map, human_channels
from gaitevo.robot import RobotSpec

CYCLE_SAMPLES = 240


@dataclasses.dataclass(frozen=True)
class GaitCycle:
    """One human gait cycle sampled at ``N`` phases ``i / N`` (periodic).

    Attributes:
      q: ``float[N, J]`` robot-joint angles before clipping, radians.
      contact: ``float[N, 2]`` foot contact (left, right).
      root_vel: ``float[N, 3]`` human root velocity (forward, left, up), m/s.
      stride_s: human stride duration, s.
      leg_length_m: human hip-to-ankle length, m.
    """

    q: np.ndarray
    contact: np.ndarray
    root_vel: np.ndarray
    stride_s: float
    leg_length_m: float

    @property
    def stride_length_m(self) -> float:
        """Human stride length, m (mean forward speed times stride time)."""
        return float(np.mean(self.root_vel[:, 0]) * self.stride_s)


def _interp(t: np.ndarray, x: np.ndarray, rate_hz: float) -> np.ndarray:
    """Linear interpolation of ``x[T, ...]`` sampled at ``rate_hz`` at times ``t``."""
    f = np.clip(t * rate_hz, 0, len(x) - 1)
    i0 = np.floor(f).astype(int)
    i1 = np.minimum(i0 + 1, len(x) - 1)
    w = (f - i0).reshape((-1,) + (1,) * (x.ndim - 1))
    return x[i0] * (1 - w) + x[i1] * w


def cycle_from_kinematics(kin: Kinematics, robot: RobotSpec, contact_height_m: float = 0.025,
                          sole_tilt: float = 0.0) -> tuple[GaitCycle, dict]:
    """Find one stride in a capture and sample it as a :class:`GaitCycle`."""
    fs = kin.frame_rate_hz
    ch = human_channels(kin, flat_feet(kin, contact_height_m), sole_tilt)
    q_raw, _, _ = apply_joint_map(ch, robot.joint_names, robot.joint_map,
                                  np.full(robot.n_joints, -np.inf),
                                  np.full(robot.n_joints, np.inf), 0.0)
    contact = foot_contacts(kin, contact_height_m)
    legs = np.stack([ch[f"{s}_{j}"] for s in "lr" for j in ("hip_pitch", "knee", "ankle_pitch")], 1)
    try:
        period = stride_period(legs, fs)
    except ValueError as e:
        from gaitevo.errors import InputFormatError
        raise InputFormatError(str(e), kin.source) from None
    n = kin.n_frames
    strikes = [h for h in heel_strikes(contact[:, 0]) if h + period * fs < n - 1]
    t0 = strikes[0] / fs if strikes else 0.0
    phases = np.arange(CYCLE_SAMPLES) / CYCLE_SAMPLES
    t = t0 + phases * period
    q0, q1 = _interp(np.array([t0]), q_raw, fs)[0], _interp(np.array([t0 + period]), q_raw, fs)[0]
    q = _interp(t, q_raw, fs) - phases[:, None] * (q1 - q0)[None]
    c = _interp(t, contact.astype(float), fs)
    # Root velocity in the walking frame of this stride.
    root = kin.root_position()
    vel = np.gradient(root, 1.0 / fs, axis=0)
    p0, p1 = _interp(np.array([t0, t0 + period]), root, fs)
    heading = (p1 - p0)[:2]
    heading = heading / max(np.linalg.norm(heading), 1e-9)
    left = np.array([-heading[1], heading[0]])
    v = _interp(t, vel, fs)
    rv = np.stack([v[:, :2] @ heading, v[:, :2] @ left, v[:, 2]], axis=1)
    info = {"stride_s_human": period, "cycle_start_frame": int(round(t0 * fs)),
            "heel_strikes_left": heel_strikes(contact[:, 0]),
            "heel_strikes_right": heel_strikes(contact[:, 1]),
            "stride_length_m_human": float(np.linalg.norm(p1 - p0)),
            "source_frames": n, "source_hz": fs,
            "root_travel_m_human": float(np.linalg.norm((root[-1] - root[0])[:2]))}
    return GaitCycle(q=q, contact=c, root_vel=rv, stride_s=period,
                     leg_length_m=kin.leg_length_m()), info


def mirror_map(robot: RobotSpec, model=None) -> tuple[np.ndarray, np.ndarray]:
    """Left-right mirror of the robot's joints: ``partner[J]`` (the joint its
    mirrored channel drives, else the ``l_``/``r_`` or ``left_``/``right_`` twin,
    or the joint itself) and ``sign[J]``.

    Reflecting a pose through the sagittal plane :math:`P = \\mathrm{diag}(1, -1, 1)`
    turns a rotation :math:`\\theta` about axis :math:`a` into :math:`-\\theta`
    about :math:`P a`, so joint ``j`` at :math:`\\theta` becomes its partner
    ``p`` at :math:`-(P a_j \\cdot a_p)\\,\\theta` (axes from the MJCF, or from its loaded
    ``model``).
    """
    import mujoco
    if model is None:
        model = mujoco.MjModel.from_xml_path(str(robot.mjcf_path))
    names = list(robot.joint_names)

    by_channel = {e.channel: j for j, e in robot.joint_map.items() if e.channel}

    def twin(n):
        ch = robot.joint_map[n].channel if n in robot.joint_map else None
        if ch and ch[:2] in ("l_", "r_"):  # the joint the mirrored channel drives
            other = by_channel.get({"l_": "r_", "r_": "l_"}[ch[:2]] + ch[2:])
            if other in names:
                return names.index(other)
        for a, b in (("l_", "r_"), ("r_", "l_"), ("left_", "right_"), ("right_", "left_")):
            if n.startswith(a) and b + n[len(a):] in names:
                return names.index(b + n[len(a):])
        return names.index(n)

    P = np.array([1.0, -1.0, 1.0])
    axis = np.array([model.jnt_axis[model.joint(n).id] for n in names])
    partner = np.array([twin(n) for n in names])
    sign = -np.einsum("ji,ji->j", P * axis, axis[partner])
    return partner, np.round(sign)


def symmetrize(cycle: GaitCycle, robot: RobotSpec) -> GaitCycle:
    r"""The symmetric gait nearest to ``cycle``: each joint becomes the mean of
    itself and its mirrored partner half a cycle later,
    :math:`q_j(\phi) \leftarrow \tfrac12\,(q_j(\phi) + s_j\, q_{p(j)}(\phi + \tfrac12))`
    (:func:`mirror_map`); contacts and root velocity likewise (lateral velocity
    mirrored). A capture's left-right asymmetries (a limp, feet crossing, a
    constant turn) would otherwise make the robot curve or lean.
    """
    partner, sign = mirror_map(robot)
    N = len(cycle.q)
    half = N // 2

    def later(x):
        return np.roll(x, -half, axis=0)

    q = 0.5 * (cycle.q + sign[None] * later(cycle.q[:, partner]))
    c = 0.5 * (cycle.contact + later(cycle.contact[:, ::-1]))
    v = 0.5 * (cycle.root_vel + np.array([1.0, -1.0, 1.0]) * later(cycle.root_vel))
    return dataclasses.replace(cycle, q=q, contact=c, root_vel=v)


def _channels(robot: RobotSpec) -> dict:
    """channel -> (joint index, joint map entry)."""
    chan = {}
    for j, name in enumerate(robot.joint_names):
        e = robot.joint_map.get(name)
        if e is not None and e.channel:
            chan[e.channel] = (j, e)
    return chan


def _legs(chan) -> list[str]:
    return [s for s in "lr" if all(f"{s}_{k}" in chan for k in ("hip_pitch", "knee",
                                                                  "ankle_pitch"))]


def _stance_mean(cycle: GaitCycle, chan, c: str, side: str) -> float:
    """Channel ``c``'s mean over the stance phase of leg ``side`` (channel space)."""
    j, e = chan[c]
    w = cycle.contact[:, 0 if side == "l" else 1]
    w = w if w.sum() > 0 else np.ones_like(w)
    return float((np.sum(w * cycle.q[:, j]) / w.sum() - e.offset) / (e.sign * e.scale))


def crouch(cycle: GaitCycle, robot: RobotSpec) -> tuple[np.ndarray, float]:
    r"""``(offset[J], c)``: the knee flexion ``c`` that brings the gait's stance
    knee up to the robot's ``stance_knee_rad``, as joint offsets: knee ``+c``, hip
    and ankle pitch ``-c/2`` each, so the thigh tilts forward over the foot, the
    sole stays where it was and the trunk upright. Small robots balance far better
    on bent knees (a straight knee is a singular, stiff leg); captures differ in
    how bent theirs are (CMU's about 26 degrees in stance, Bandai-Namco's 19, the
    normative gait's 12), and the robot's preference should not depend on that.
    The robot's ``stance_lean_rad``, taken off the ankle pitch as well, leans the body
    that far forward over its feet (a robot whose ankles sit near its heels stands so)."""
    chan = _channels(robot)
    legs = _legs(chan)
    out = np.zeros(robot.n_joints)
    lean = robot.stance_lean_rad
    if not legs or (robot.stance_knee_rad <= 0 and lean == 0):
        return out, 0.0
    knee = np.mean([_stance_mean(cycle, chan, f"{s}_knee", s) for s in legs])
    c = max(0.0, robot.stance_knee_rad - knee) if robot.stance_knee_rad > 0 else 0.0
    for s in legs:
        for k, v in (("knee", c), ("hip_pitch", -c / 2), ("ankle_pitch", -c / 2 - lean)):
            j, e = chan[f"{s}_{k}"]
            out[j] = e.sign * e.scale * v
    return out, float(c)


def stance_pose(cycle: GaitCycle, robot: RobotSpec) -> np.ndarray:
    """A symmetric standing pose with both soles flat, taken from the cycle, ``float[J]``.

    In channel space (before each joint's sign/scale/offset): hip and knee
    pitch take the mean over both legs' stance phases; ankle pitch is
    ``-(hip + knee)`` so each sole is parallel to the (level) pelvis; hip yaw,
    hip roll and ankle roll are 0; every other joint takes its cycle mean. (The
    capture's own stance means are neither symmetric nor flat-footed, and a
    robot started in them falls over backwards within a second.)
    """
    q = cycle.q.mean(0)
    chan = _channels(robot)
    legs = _legs(chan)
    if legs:
        hip = np.mean([_stance_mean(cycle, chan, f"{s}_hip_pitch", s) for s in legs])
        knee = np.mean([_stance_mean(cycle, chan, f"{s}_knee", s) for s in legs])
        values = {"hip_pitch": hip, "knee": knee, "ankle_pitch": -(hip + knee),
                  "hip_yaw": 0.0, "hip_roll": 0.0, "ankle_roll": 0.0}
        for s in "lr":
            for k, v in values.items():
                if f"{s}_{k}" in chan:
                    j, e = chan[f"{s}_{k}"]
                    q[j] = e.sign * e.scale * v + e.offset
    return q


def reference_from_cycle(cycle: GaitCycle, robot: RobotSpec, opts: ReferenceOptions,
                         meta: dict | None = None) -> Reference:
    """Loop a :class:`GaitCycle` into fixed-length robot reference arrays."""
    ratio = robot.leg_length_m / cycle.leg_length_m
    s = np.sqrt(ratio) if opts.time_scale == "froude" else float(opts.time_scale_value)
    s = s / opts.speed
    stride_r = cycle.stride_s * s
    dt = 1.0 / opts.control_hz
    T = int(round(opts.duration_s * opts.control_hz))
    tau = np.arange(T) * dt
    phase = np.mod(tau / stride_r, 1.0)
    N = len(cycle.q)
    f = phase * N
    i0 = np.floor(f).astype(int) % N
    i1 = (i0 + 1) % N
    w = (f - np.floor(f))[:, None]

    def at(x):
        return x[i0] * (1 - w) + x[i1] * w

    if opts.ramp_in_s > 0:
        r = np.clip(tau / opts.ramp_in_s, 0.0, 1.0)
        alpha = (r * r * (3 - 2 * r))[:, None]
    else:
        alpha = np.ones((T, 1))
    q_start = stance_pose(cycle, robot)
    amp = opts.amplitude_for(cycle.stride_length_m, cycle.leg_length_m)
    bend, bend_rad = crouch(cycle, robot)
    q_h = q_start + alpha * amp * (at(cycle.q) - q_start) + bend
    lo = robot.joint_lower + opts.limit_margin_rad
    hi = robot.joint_upper - opts.limit_margin_rad
    q = np.clip(q_h, lo, hi)
    clipped = {n: float(np.mean((q_h[:, j] < lo[j]) | (q_h[:, j] > hi[j])))
               for j, n in enumerate(robot.joint_names)}
    dq = np.gradient(q, dt, axis=0)
    root_vel = alpha * at(cycle.root_vel) * (ratio / s)
    root_vel[:, :2] *= amp
    contact = np.where(alpha < 0.5, 1.0, (at(cycle.contact) > 0.5).astype(float))
    arrays = ReferenceArrays(
        q=q.astype(np.float32), dq=dq.astype(np.float32), phase=phase.astype(np.float32),
        root_vel=root_vel.astype(np.float32), contact=contact.astype(np.float32),
        mask=np.ones(T, np.float32), length=np.array(T, np.int32),
        dt=np.array(dt, np.float32))
    meta = dict(meta or {})
    meta.update({
        "robot": robot.name, "joint_names": list(robot.joint_names),
        "control_hz": opts.control_hz, "duration_s": opts.duration_s,
        "time_scale": s, "time_scale_mode": str(opts.time_scale), "speed": opts.speed,
        "ramp_in_s": opts.ramp_in_s, "sole_tilt": opts.sole_tilt,
        "symmetric": opts.symmetric, "amplitude": amp, "crouch_rad": bend_rad,
        "lean_rad": robot.stance_lean_rad,
        "stride_s_human": cycle.stride_s,
        "stride_s": stride_r, "leg_length_m_human": cycle.leg_length_m,
        "leg_length_m_robot": robot.leg_length_m, "clipped_fraction": clipped,
        "stride_length_m": float(np.mean(cycle.root_vel[:, 0]) * cycle.stride_s * ratio
                                 * amp),
        "mean_speed_mps": float(np.mean(cycle.root_vel[:, 0]) * ratio / s * amp),
    })
    ref = Reference(arrays=arrays, q_human=q_h.astype(np.float32), meta=meta,
                    human_cycle=np.asarray(cycle.q, np.float32))
    meta["reference_distance_m"] = ref.distance_m()
    return ref


def _drop_tpose(kin: Kinematics, jump_m: float = 0.05) -> tuple[Kinematics, int]:
    """Drop leading frames that jump (a T-pose before the take, as in CMU BVH)."""
    n = 0
    pts = np.concatenate([kin.start, kin.end], axis=1)
    while n < min(5, kin.n_frames - 2):
        if np.max(np.linalg.norm(pts[n + 1] - pts[n], axis=-1)) > jump_m:
            n += 1
        else:
            break
    return (kin.drop_frames(n) if n else kin), n


def walk_stretch(paths, opts: ReferenceOptions = ReferenceOptions()):
    """The capture's walk: ``(kin, dropped, walk)``, the kinematics of the stretch
    the reference is made from (the longest steady walk, or ``opts.trim_s``),
    the leading frames dropped and the walk detector's findings."""
    from gaitevo.errors import InputFormatError
    from gaitevo.mocap import load_kinematics
    from gaitevo.reference.gait import foot_contacts
    from gaitevo.reference.walk import check_alternation, frame_rate_hint, trim_span, walk_span
    kin = load_kinematics(*paths, bvh_unit=opts.bvh_unit_value, skeleton_map=opts.skeleton_map)
    if opts.frame_time_s is not None:
        kin = dataclasses.replace(kin, frame_rate_hz=1.0 / opts.frame_time_s)
    kin, dropped = _drop_tpose(kin)
    fs, source = kin.frame_rate_hz, kin.source
    try:
        if opts.trim_s is not None:
            a, b, walk = trim_span(opts.trim_s, kin.n_frames, fs, source)
        else:
            a, b, walk = walk_span(kin.root_position()[:, :2], fs, kin.leg_length_m(), source)
    except InputFormatError as e:
        hint = frame_rate_hint(kin.foot_points()[:, :, 0, 2], fs)
        if hint:
            raise InputFormatError(f"{e.message}; {hint}", source) from None
        raise
    span = kin.frames(a, b)
    walk.update(check_alternation(foot_contacts(span, opts.contact_height_m), fs, source))
    return span, dropped, walk


def build_reference(paths: list[str | Path], robot: RobotSpec,
                    opts: ReferenceOptions = ReferenceOptions()) -> Reference:
    """Reference arrays from mocap files (``[asf, amc]``, ``[bvh]``): the
    skeleton mapped by meaning, the gait cycle taken from the longest steady
    walk (or ``opts.trim_s``), refused if it does not travel."""
    from gaitevo.reference.walk import check_stride
    kin, dropped, walk = walk_stretch(paths, opts)
    fs, source = kin.frame_rate_hz, kin.source
    cycle, info = cycle_from_kinematics(kin, robot, opts.contact_height_m, opts.sole_tilt)
    check_stride(info["stride_length_m_human"], cycle.stride_s, cycle.leg_length_m, source)
    if opts.symmetric:
        cycle = symmetrize(cycle, robot)
    walk["walk_span_s"] = [dropped / fs + t for t in walk["walk_span_s"]]
    meta = {"source": [Path(p).name for p in paths],
            "source_sha256": {Path(p).name: sha256_file(p) for p in paths},
            "dropped_leading_frames": dropped, **info, **walk,
            **human_gait_meta(walk_of(kin, robot, opts, cycle.stride_s))}
    return reference_from_cycle(cycle, robot, opts, meta)

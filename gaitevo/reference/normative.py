"""The built-in reference: a normative adult gait cycle from published curves.

Sagittal hip, knee and ankle angles follow the shape of the normative adult
curves of Winter (*Biomechanics and Motor Control of Human Movement*, 4th ed.,
2009, ch. 4 and appendix) and Perry & Burnfield (*Gait Analysis*, 2nd ed.,
2010): heel strike at 0 %, toe-off at 60 % of the stride. The curves here are
periodic cubic splines through keypoints read off those curves (degrees,
flexion/dorsiflexion positive), so they are approximations of the means, not
the data themselves. Frontal hip motion, pelvic rotation (the thighs' yaw
against the pelvis), the thorax's counter-rotation, arm swing (opposite to the
same-side leg) and elbow flexion are small, typical values: without the
transverse rotations only the stance foot resists the swing leg's yaw, and a
walker turns. The right side is the left shifted by half a cycle. Stride 1.1 s, leg 0.88 m, speed 1.3 m/s: an average
adult at a comfortable pace.

This needs no external file, so ``gaitevo run configs/default.yaml`` works on
a fresh machine; its arrays are committed as ``mocap_data/normative_qrio.npz``
and rebuilt by ``gaitevo mocap normative``.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from gaitevo.reference.build import CYCLE_SAMPLES, GaitCycle, reference_from_cycle
from gaitevo.reference.human import HumanWalk, human_gait_meta
from gaitevo.reference.options import ReferenceOptions
from gaitevo.robot.joint_map import apply_joint_map
from gaitevo.robot import RobotSpec

STRIDE_S = 1.1
LEG_LENGTH_M = 0.88
SPEED_MPS = 1.3
TOE_OFF = 0.60

# (percent of stride, degrees)
HIP_FLEXION = [(0, 30), (10, 28), (30, 10), (50, -8), (58, -6), (70, 14), (85, 32), (95, 31)]
KNEE_FLEXION = [(0, 3), (15, 18), (30, 9), (40, 5), (50, 9), (62, 40), (73, 62), (85, 35),
                (95, 5)]
ANKLE_DORSIFLEXION = [(0, 0), (8, -6), (20, 4), (45, 10), (55, 2), (62, -16), (70, -8), (80, 0),
                      (92, 0)]
HIP_ADDUCTION = [(0, 0), (15, 6), (45, 3), (60, -3), (80, -4), (92, -1)]
ARM_SWING_GAIN = 0.4  # shoulder extension per degree of same-side hip flexion
ELBOW_FLEXION_DEG = 20.0
PELVIC_ROTATION_DEG = 5.0  # Perry & Burnfield: about 5 degrees each way
THORAX_ROTATION_DEG = 6.0  # counter-rotation of the thorax over the pelvis
SHOULDER_ABDUCTION_DEG = 5.0


def _periodic(points, phases):
    x = np.array([p for p, _ in points], dtype=float) / 100.0
    y = np.deg2rad(np.array([v for _, v in points], dtype=float))
    spline = CubicSpline(np.append(x, 1.0 + x[0]), np.append(y, y[0]), bc_type="periodic")
    return spline(np.mod(phases - x[0], 1.0) + x[0])


def normative_channels(phases: np.ndarray, sole_tilt: float = 0.0) -> dict[str, np.ndarray]:
    """Anatomical channels (robot convention) at stride ``phases`` in ``[0, 1)``.

    ``sole_tilt`` scales the sole's pitch from level (pelvis level: hip +
    knee + ankle pitch), as :func:`gaitevo.reference.retarget.sole_frames` does
    for captures.
    """
    out = {}
    for side, shift in (("l", 0.0), ("r", 0.5)):
        ph = np.mod(phases - shift, 1.0)
        hip = _periodic(HIP_FLEXION, ph)
        sign = 1.0 if side == "l" else -1.0
        # Pelvic rotation in the transverse plane (about 5 degrees each way, forward
        # on the side of the leading leg at its heel strike): both thighs turn
        # relative to the pelvis alike.
        out[f"{side}_hip_yaw"] = np.deg2rad(PELVIC_ROTATION_DEG) * np.cos(2 * np.pi * phases)
        out[f"{side}_hip_roll"] = -sign * _periodic(HIP_ADDUCTION, ph)
        out[f"{side}_hip_pitch"] = -hip
        out[f"{side}_knee"] = _periodic(KNEE_FLEXION, ph)
        ankle = -_periodic(ANKLE_DORSIFLEXION, ph)
        sole = out[f"{side}_hip_pitch"] + out[f"{side}_knee"] + ankle
        out[f"{side}_ankle_pitch"] = ankle - (1.0 - sole_tilt) * sole
        out[f"{side}_ankle_roll"] = -out[f"{side}_hip_roll"]  # keep the sole level
        out[f"{side}_shoulder_pitch"] = ARM_SWING_GAIN * (hip - hip.mean())
        out[f"{side}_shoulder_roll"] = sign * np.deg2rad(SHOULDER_ABDUCTION_DEG) * np.ones_like(ph)
        out[f"{side}_elbow"] = -np.deg2rad(ELBOW_FLEXION_DEG) * np.ones_like(ph)
    for k in ("waist_pitch", "waist_roll", "neck_yaw", "neck_pitch"):
        out[k] = np.zeros_like(phases)
    # The thorax turns against the pelvis, with the arms (counter-rotation).
    out["waist_yaw"] = np.deg2rad(THORAX_ROTATION_DEG) * np.cos(2 * np.pi * (phases - 0.1))
    return out


def normative_cycle(robot: RobotSpec, sole_tilt: float = 0.0) -> GaitCycle:
    phases = np.arange(CYCLE_SAMPLES) / CYCLE_SAMPLES
    ch = normative_channels(phases, sole_tilt)
    q, _, _ = apply_joint_map(ch, robot.joint_names, robot.joint_map,
                              np.full(robot.n_joints, -np.inf), np.full(robot.n_joints, np.inf), 0)
    left = (phases < TOE_OFF).astype(float)
    right = (np.mod(phases - 0.5, 1.0) < TOE_OFF).astype(float)
    fwd = SPEED_MPS * (1.0 + 0.08 * np.cos(4 * np.pi * phases))
    vel = np.stack([fwd, 0.05 * np.sin(2 * np.pi * phases), 0.1 * np.sin(4 * np.pi * phases)], 1)
    return GaitCycle(q=q, contact=np.stack([left, right], 1), root_vel=vel, stride_s=STRIDE_S,
                     leg_length_m=LEG_LENGTH_M)


def normative_walk(robot: RobotSpec, opts: ReferenceOptions = ReferenceOptions(),
                   strides: int = 6) -> HumanWalk:
    """The normative gait as a :class:`~gaitevo.reference.human.HumanWalk` of
    ``strides`` strides (no feet or trunk: the curves give joint angles only)."""
    c = normative_cycle(robot, opts.sole_tilt)
    fs = len(c.q) / c.stride_s
    root = np.cumsum(np.tile(c.root_vel, (strides, 1)), axis=0) / fs
    return HumanWalk(q=np.tile(c.q, (strides, 1)), contact=np.tile(c.contact > 0.5, (strides, 1)),
                     feet=None, root=root, torso_rp=None, fs=fs, leg_m=c.leg_length_m,
                     source="built-in normative gait", stride_s=c.stride_s)


def normative_reference(robot: RobotSpec, opts: ReferenceOptions = ReferenceOptions()):
    """The built-in default :class:`~gaitevo.reference.arrays.Reference`."""
    meta = {"source": ["builtin:normative"], "source_sha256": {},
            "description": "normative adult gait (Winter 2009 / Perry 2010 curve shapes)",
            **human_gait_meta(normative_walk(robot, opts))}
    cycle = normative_cycle(robot, opts.sole_tilt)
    if opts.symmetric:  # already symmetric by construction; kept for the same options
        from gaitevo.reference.build import symmetrize
        cycle = symmetrize(cycle, robot)
    return reference_from_cycle(cycle, robot, opts, meta)

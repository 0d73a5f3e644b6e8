r"""Controller inputs, normalised to about unit scale (numpy or jax.numpy).

``o = [roll/0.5, pitch/0.5, gyro/4, touch_L/W, touch_R/W, sin 2πφ, cos 2πφ,
(yaw/0.5,) (v_x/0.5, v_y/0.5,) (v_x sin 2πφ/0.5, v_x cos 2πφ/0.5, v_y sin 2πφ/0.5,
v_y cos 2πφ/0.5,) (q_target - q)/0.2 ...]`` with roll and pitch of
the torso IMU (radians), its angular velocity (rad/s), foot normal forces over
the robot's weight ``W`` (N), the gait phase ``φ``, with ``heading`` the IMU's
yaw from the start (the robot starts facing +x, so a walker can hold its
course), with ``velocity`` the IMU's forward and sideways velocity in its own
frame (m/s: what a push changes first), with ``phase_velocity`` that velocity times
the sine and cosine of the gait phase (a linear controller's first-order Fourier
expansion of a phase-dependent velocity gain: which leg swings decides which hip
places the next step) and with ``joint_errors`` the corrected joints' tracking
errors. Non-finite readings become 0.
"""

from __future__ import annotations

ROLL_PITCH_SCALE_RAD = 0.5
GYRO_SCALE_RADPS = 4.0
JOINT_ERROR_SCALE_RAD = 0.2
N_BASE_OBS = 9


HEADING_SCALE_RAD = 0.5
VELOCITY_SCALE_MPS = 0.5


def n_obs(n_corrected: int, joint_errors: bool, heading: bool = False,
          velocity: bool = False, phase_velocity: bool = False) -> int:
    return (N_BASE_OBS + (n_corrected if joint_errors else 0) + int(heading)
            + 2 * int(velocity) + 4 * int(phase_velocity))


def roll_pitch(xp, quat):
    """Roll and pitch (radians) of a ``w, x, y, z`` quaternion, ``[..., 4] -> [..., 2]``."""
    w, x, y, z = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    roll = xp.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = xp.arcsin(xp.clip(2 * (w * y - z * x), -1.0, 1.0))
    return xp.stack([roll, pitch], axis=-1)


def yaw(xp, quat):
    """Yaw (radians) of a ``w, x, y, z`` quaternion, ``[..., 4] -> [...]``."""
    w, x, y, z = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    return xp.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def observe(xp, quat, gyro, touch, weight_n, phase, joint_error=None, heading: bool = False,
            velocity=None, phase_velocity: bool = False):
    """Assemble ``float[..., n_obs]`` from raw sensor readings (``velocity``:
    the IMU's velocimeter, ``[..., 3]`` m/s, or None; ``phase_velocity`` needs it)."""
    sc = xp.stack([xp.sin(2 * xp.pi * phase), xp.cos(2 * xp.pi * phase)], axis=-1)
    parts = [roll_pitch(xp, quat) / ROLL_PITCH_SCALE_RAD, gyro / GYRO_SCALE_RADPS,
             touch / weight_n, sc]
    if heading:
        parts.append(yaw(xp, quat)[..., None] / HEADING_SCALE_RAD)
    if velocity is not None:
        v = velocity[..., :2] / VELOCITY_SCALE_MPS
        parts.append(v)
        if phase_velocity:  # [v_x sin, v_x cos, v_y sin, v_y cos]
            parts.append((v[..., :, None] * sc[..., None, :]).reshape(v.shape[:-1] + (4,)))
    if joint_error is not None:
        parts.append(joint_error / JOINT_ERROR_SCALE_RAD)
    o = xp.concatenate([xp.broadcast_to(p, parts[0].shape[:-1] + p.shape[-1:]) for p in parts],
                       axis=-1)
    return xp.clip(xp.where(xp.isfinite(o), o, 0.0), -10.0, 10.0)

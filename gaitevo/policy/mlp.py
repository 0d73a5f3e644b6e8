r"""The controller: a small MLP (by default a single layer) over one flat weight vector.

.. math::
   h_0 = o,\quad h_{i+1} = \sigma(W_i h_i + b_i),\quad
   \delta = \Delta_{\max} \tanh(W_L h_L + b_L)

``o`` is the normalised observation (:mod:`gaitevo.policy.observation`),
``\delta`` the bounded corrections (radians) added to the reference targets
of the corrected joints. With ``phase_rate`` :math:`\rho > 0` the network has
one more output, the gait-phase rate :math:`r = \rho \tanh(\cdot)`: the
reference advances :math:`1 + r` control steps per step (slower or faster
steps, the classic way out of a push; :mod:`gaitevo.rollout.step`). The flat
layout is, layer by layer, ``W`` (row-major ``[in, out]``) then ``b``. The
output layer starts at zero, so the initial controller makes no correction
(and keeps the reference's pace) and replays the reference exactly.

``apply`` takes an array namespace (``numpy`` or ``jax.numpy``) so the MJX
and native backends run the very same function.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from gaitevo.schema import param, require

#: Hips and ankles in pitch (sagittal balance: the largest disturbances in
#: walking) plus hip roll (frontal balance by shifting the pelvis and placing
#: the swing foot; at the hip it moves the whole body, at the ankle only the
#: centre of pressure within a 6.5 cm wide sole).
DEFAULT_JOINTS = ("l_hip_roll", "l_hip_pitch", "l_ankle_pitch",
                  "r_hip_roll", "r_hip_pitch", "r_ankle_pitch")

#: The robust search's joints (a run's default, ``gaitevo run default``): the
#: ankles in roll as well, which set the swing foot's roll for its landing and
#: move the centre of pressure across the sole. With them the default's walkers
#: took sideways pushes better and came sooner (docs/ABLATIONS.md, 0.2.0);
#: the one-world search (``nominal``) keeps the six, where they only slowed it.
BALANCE_JOINTS = ("l_hip_roll", "l_hip_pitch", "l_ankle_pitch", "l_ankle_roll",
                  "r_hip_roll", "r_hip_pitch", "r_ankle_pitch", "r_ankle_roll")

ACTIVATIONS = ("tanh", "relu", "elu", "sigmoid")


@dataclasses.dataclass(frozen=True)
class PolicyConfig:
    """Controller shape (config section ``controller``).

    The default is a single-layer network, :math:`\\delta = \\Delta_{\\max}
    \\tanh(W o + b)`: 10 inputs (with the heading) to 6 corrections, 66 weights.
    Few weights keep the search space small; the heading input lets a walker
    hold its course. A run's config (``controller``) adds the IMU's velocity and
    corrects the ankles' roll as well (:data:`BALANCE_JOINTS`): 12 inputs to 8
    corrections, 104 weights (``phase_velocity``: 16 inputs, 136 weights; the
    ``nominal`` config: 10 inputs to 6, 66). Hidden layers
    (``hidden: [16]``) are there for controllers that need more (the git log
    compares them).
    """

    hidden: tuple[int, ...] = param((), "", "hidden layer widths ([] for a single-layer "
                                    "controller)")
    activation: str = param("tanh", "", f"hidden activation: {', '.join(ACTIVATIONS)}")
    max_delta_rad: float = param(0.5, "rad", "bound of each correction (tanh-scaled)")
    joints: tuple[str, ...] = param(DEFAULT_JOINTS, "", "robot joints the controller corrects")
    joint_errors: bool = param(False, "", "also observe (target - measured) of those joints")
    heading: bool = param(True, "", "also observe the torso's yaw from the start (to hold "
                          "a course)")
    velocity: bool = param(False, "", "also observe the IMU's forward and sideways velocity "
                           "(m/s, its own frame: what a push changes first)")
    phase_velocity: bool = param(False, "", "also observe that velocity times the sine and "
                                 "cosine of the gait phase (a gain on it that depends on "
                                 "which leg swings; needs velocity)")
    phase_rate: float = param(0.0, "1", "bound of a gait-phase rate output: the reference "
                              "advances 1 +- this many steps a control step (0: no such "
                              "output)")
    symmetric: bool = param(False, "", "one network for both legs: the right leg's "
                            "corrections are the left's of the mirrored observation half a "
                            "cycle on (left-right symmetric by construction, about half the "
                            "weights; every corrected joint's mirror twin corrected too)")

    def check(self):
        require(self.activation in ACTIVATIONS, "activation", f"one of {', '.join(ACTIVATIONS)}")
        require(0 < self.max_delta_rad <= 1.5, "max_delta_rad", "must be in (0, 1.5]")
        require(self.velocity or not self.phase_velocity, "phase_velocity",
                "needs velocity: true")
        require(0 <= self.phase_rate <= 0.9, "phase_rate", "must be in [0, 0.9]")
        require(all(1 <= h <= 4096 for h in self.hidden), "hidden", "widths must be in [1, 4096]")
        require(len(self.hidden) <= 8, "hidden", "at most 8 hidden layers")
        require(len(self.joints) >= 1, "joints", "at least one joint")
        require(len(set(self.joints)) == len(self.joints), "joints", "a joint is listed twice")


def n_outputs(cfg: PolicyConfig) -> int:
    """The network's outputs: a correction per joint, and the phase rate if any."""
    return len(cfg.joints) + int(cfg.phase_rate > 0)


def layer_sizes(cfg: PolicyConfig, n_obs: int) -> list[int]:
    """The network :func:`apply` runs (a symmetric one's hidden layers twice as wide:
    :mod:`gaitevo.policy.symmetry`)."""
    return [n_obs, *(h * (1 + int(cfg.symmetric)) for h in cfg.hidden), n_outputs(cfg)]


def n_weights(sizes) -> int:
    """Length of the flat weight vector of a network of these layer sizes."""
    return int(sum(a * b + b for a, b in zip(sizes[:-1], sizes[1:])))


def n_params(cfg: PolicyConfig, n_obs: int) -> int:
    """Length of the flat weight vector :func:`apply` reads (a symmetric controller
    searches fewer: :class:`gaitevo.policy.symmetry.Expansion`)."""
    return n_weights(layer_sizes(cfg, n_obs))


def init_params(cfg: PolicyConfig, n_obs: int, rng: np.random.Generator | None = None,
                scale: float = 1.0, sizes=None) -> np.ndarray:
    """Glorot-scaled hidden layers and a zero output layer ("no correction");
    ``sizes``: the searched network's layer sizes where they are not
    :func:`layer_sizes`'s (a symmetric controller's, ``Problem.param_sizes``)."""
    if cfg.symmetric and sizes is None:
        raise ValueError("a symmetric controller's searched weights: pass sizes "
                         "(Problem.param_sizes)")
    rng = rng or np.random.default_rng(0)
    s = list(sizes) if sizes is not None else layer_sizes(cfg, n_obs)
    out = []
    for i, (a, b) in enumerate(zip(s[:-1], s[1:])):
        last = i == len(s) - 2
        w = np.zeros((a, b)) if last else rng.normal(0, scale * np.sqrt(2.0 / (a + b)), (a, b))
        out += [w.ravel(), np.zeros(b)]
    return np.concatenate(out).astype(np.float32)


def _act(xp, name, x):
    if name == "tanh":
        return xp.tanh(x)
    if name == "relu":
        return xp.maximum(x, 0)
    if name == "elu":
        return xp.where(x > 0, x, xp.exp(xp.minimum(x, 0)) - 1)
    if name == "sigmoid":
        return 1 / (1 + xp.exp(-x))
    raise ValueError(f"unknown activation {name!r}")


def apply(xp, cfg: PolicyConfig, params, obs):
    """Corrections ``float[..., n_joints]`` (radians) for ``obs[..., n_obs]``,
    then the phase rate where ``cfg.phase_rate > 0`` (``float[..., n_outputs]``).

    ``params`` is ``float[n_params]`` or batched ``float[B, n_params]`` with
    ``obs[B, n_obs]``. Non-finite weights give zero correction, never NaN.
    """
    n_obs = obs.shape[-1]
    s = layer_sizes(cfg, n_obs)
    batched = params.ndim == 2
    h = obs
    k = 0
    for i, (a, b) in enumerate(zip(s[:-1], s[1:])):
        w = params[..., k:k + a * b].reshape(((params.shape[0],) if batched else ()) + (a, b))
        k += a * b
        bias = params[..., k:k + b]
        k += b
        z = (xp.einsum("bi,bij->bj", h, w) if batched else h @ w) + bias
        h = _act(xp, cfg.activation, z) if i < len(s) - 2 else z
    bound = cfg.max_delta_rad if cfg.phase_rate <= 0 else \
        xp.asarray([cfg.max_delta_rad] * len(cfg.joints) + [cfg.phase_rate], h.dtype)
    delta = bound * xp.tanh(h)
    return xp.where(xp.isfinite(delta), delta, 0.0)

r"""Mirror-symmetric controllers (``controller.symmetric``): one network for both legs.

A walk is left-right symmetric: what the left leg does at gait phase :math:`\phi`, the
right leg does, mirrored, half a cycle later. A symmetric controller keeps that by
construction. With :math:`M` the mirror of an observation (reflected through the robot's
sagittal plane: roll, yaw, the roll and yaw rates and the sideways velocity change sign,
the feet's touch readings and the corrected joints' errors swap sides, and the phase moves
half a cycle, so its sine and cosine change sign) and :math:`M_\delta` that of the
corrections (each joint takes its mirror twin's, signed by their axes:
:func:`gaitevo.reference.build.mirror_map`), the controller satisfies

.. math:: \delta(M o) = M_\delta\, \delta(o).

It is built from a network :math:`g` with one output per mirror pair of corrected joints
(its first-listed joint's), one per joint that is its own twin (a waist) and the phase
rate: the first joint of a pair takes :math:`g(o)`, its twin :math:`s\, g(M o)`, a joint
that is its own twin (or the rate, :math:`s = 1`) the mean of the two pre-activations,
:math:`\tanh(\tfrac12 (z(o) + s\, z(M o)))`. Because :math:`M` is a signed permutation,
this is an ordinary network of the same form with tied weights (every hidden layer twice
as wide: once for :math:`o`, once for :math:`M o`): the search runs over :math:`g`'s
weights, about half as many, and :func:`expand` writes the ordinary network's, which the
episodes, the export and the standalone player run as any other controller.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from gaitevo.policy import observation as O
from gaitevo.policy.mlp import n_weights


@dataclasses.dataclass(frozen=True, eq=False)
class Expansion:
    """The ordinary network's weights from the searched ones:
    ``w = c1 * theta[i1] + c2 * theta[i2]`` (at most two terms, each exact in float32
    but for one rounding of their sum, so numpy and XLA give the same bits).

    Attributes:
      sizes: the searched network's layer sizes (``theta``'s layout, layer by layer
        ``W`` row-major ``[in, out]`` then ``b``, as :mod:`gaitevo.policy.mlp`'s).
    """

    sizes: tuple
    i1: np.ndarray
    c1: np.ndarray
    i2: np.ndarray
    c2: np.ndarray

    @property
    def n_theta(self) -> int:
        return n_weights(self.sizes)


def obs_mirror(n_corrected: int, joint_twin, joint_sign, joint_errors: bool, heading: bool,
               velocity: bool, phase_velocity: bool) -> tuple[np.ndarray, np.ndarray]:
    """``(src[n_obs], sign[n_obs])``: the mirrored observation is ``sign * o[src]``
    (the layout of :func:`gaitevo.policy.observation.observe`); ``joint_twin[K]``,
    ``joint_sign[K]``: each corrected joint's twin among the corrected joints and sign."""
    src, sign = [], []

    def add(s, g):
        src.append(len(src) + s)
        sign.append(g)

    for g in (-1, 1, -1, 1, -1):  # roll, pitch; gyro x (roll rate), y (pitch), z (yaw)
        add(0, g)
    add(1, 1)   # touch left <- right
    add(-1, 1)  # touch right <- left
    add(0, -1)  # sin 2 pi phi, half a cycle on
    add(0, -1)  # cos
    if heading:
        add(0, -1)
    if velocity:
        add(0, 1)   # forward
        add(0, -1)  # sideways
        if phase_velocity:  # v_x sin, v_x cos, v_y sin, v_y cos
            for g in (-1, -1, 1, 1):
                add(0, g)
    if joint_errors:
        base = len(src)
        for j in range(n_corrected):
            src.append(base + int(joint_twin[j]))
            sign.append(int(joint_sign[j]))
    assert len(src) == O.n_obs(n_corrected, joint_errors, heading, velocity, phase_velocity)
    return np.array(src), np.array(sign, np.float32)


def expansion(hidden: tuple, n_obs: int, obs_src, obs_sign, joint_twin, joint_sign,
              phase_rate: bool) -> Expansion:
    """The :class:`Expansion` of a symmetric controller with these hidden widths,
    ``n_obs`` inputs, the observation's mirror (:func:`obs_mirror`) and the corrected
    joints' twins and signs (``joint_twin[K]`` positions among the corrected joints,
    an involution)."""
    K = len(joint_twin)
    twin = [int(t) for t in joint_twin]
    # the searched network's outputs: the first-listed joint of each pair, each joint
    # that is its own twin, then the rate
    first = [j for j in range(K) if twin[j] >= j]
    out_of = {j: n for n, j in enumerate(first)}
    n_half = len(first) + int(phase_rate)
    sizes = (n_obs, *hidden, n_half)
    # theta's offsets, layer by layer
    offs, k = [], 0
    for a, b in zip(sizes[:-1], sizes[1:]):
        offs.append((k, k + a * b))
        k += a * b + b
    rows: list[list[tuple[int, float]]] = []

    def W(layer, i, u):  # theta index of layer's W[i, u]
        return offs[layer][0] + i * sizes[layer + 1] + u

    def B(layer, u):
        return offs[layer][1] + u

    def mirrored_in(i):  # input i of the mirrored copy reads input src[i], signed
        return int(obs_src[i]), float(obs_sign[i])

    L = len(sizes) - 1  # layers
    full_in = n_obs
    for layer in range(L - 1):  # hidden layers: [own copy | mirrored copy]
        a, b = sizes[layer], sizes[layer + 1]
        for i in range(full_in):
            for half in (0, 1):
                for u in range(b):
                    if layer == 0:
                        if half == 0:
                            rows.append([(W(0, i, u), 1.0)])
                        else:
                            s, g = mirrored_in(i)
                            rows.append([(W(0, s, u), g)])
                    else:  # block diagonal: each copy reads its own half
                        mine = (i < a) == (half == 0)
                        rows.append([(W(layer, i % a, u), 1.0 if mine else 0.0)])
        for half in (0, 1):
            for u in range(b):
                rows.append([(B(layer, u), 1.0)])
        full_in = 2 * b
    # the output layer: from the last hidden layer's two copies (or the observation)
    last = L - 1
    a = sizes[last]
    n_full_out = K + int(phase_rate)

    def term(i, n, g_out, copy):
        """Weight of full input ``i`` for searched output ``n``, its ``copy`` (0: own,
        1: mirrored) scaled by ``g_out``; ``None`` where that input is not read."""
        if last == 0:  # inputs are the observation itself; the mirrored copy is M o
            if copy == 0:
                return W(last, i, n), g_out
            s, g = mirrored_in(i)
            return W(last, s, n), g_out * g
        if (i < a) != (copy == 0):
            return None
        return W(last, i % a, n), g_out

    def parts(j):
        """Full output ``j``'s searched output and its ``(copy, coefficient)`` terms."""
        if j == K:  # the rate: the mean of both copies
            return n_half - 1, [(0, 0.5), (1, 0.5)]
        if twin[j] == j:
            return out_of[j], [(0, 0.5), (1, 0.5 * float(joint_sign[j]))]
        if twin[j] > j:
            return out_of[j], [(0, 1.0)]
        return out_of[twin[j]], [(1, float(joint_sign[j]))]

    for i in range(full_in):
        for j in range(n_full_out):
            n, ps = parts(j)
            ts = [t for t in (term(i, n, g, c) for c, g in ps) if t is not None]
            rows.append(ts or [(0, 0.0)])
    for j in range(n_full_out):  # both copies add the same bias
        n, ps = parts(j)
        rows.append([(B(last, n), sum(g for _, g in ps))])
    i1 = np.array([r[0][0] for r in rows])
    c1 = np.array([r[0][1] for r in rows], np.float32)
    i2 = np.array([r[1][0] if len(r) > 1 else r[0][0] for r in rows])
    c2 = np.array([r[1][1] if len(r) > 1 else 0.0 for r in rows], np.float32)
    return Expansion(sizes=sizes, i1=i1, c1=c1, i2=i2, c2=c2)


def expand(xp, ex: Expansion | None, theta):
    """The ordinary network's weights ``[..., n_weights]`` of the searched ``theta``
    ``[..., n_theta]`` (float32); ``ex`` None: ``theta`` itself."""
    if ex is None:
        return theta
    c1 = xp.asarray(ex.c1, theta.dtype)
    c2 = xp.asarray(ex.c2, theta.dtype)
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite weights stay so
        one = c1 * theta[..., ex.i1]
        return xp.where(c2 != 0, one + c2 * theta[..., ex.i2], one)


def joint_twins(corrected, partner, sign, names) -> tuple[np.ndarray, np.ndarray]:
    """Each corrected joint's twin as its position among ``corrected`` (robot joint
    indices), and its sign (``partner``, ``sign``: the robot's mirror,
    :func:`gaitevo.reference.build.mirror_map`); a ValueError naming a joint whose twin
    is not corrected."""
    corrected = [int(j) for j in corrected]
    twin = []
    for j in corrected:
        p = int(partner[j])
        if p not in corrected:
            raise ValueError(f"{names[j]} is corrected but not its mirror twin {names[p]}")
        twin.append(corrected.index(p))
    return np.array(twin), np.array([float(sign[j]) for j in corrected], np.float32)

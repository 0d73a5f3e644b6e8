r"""Per-episode perturbations: what is drawn, from which key, and how much.

One episode's world is a :class:`Draw`, sampled by :func:`draw` from the
episode's key alone, so the MJX and the native backend simulate the very same
pushes, noise and randomised physics (the native backend gets the draws as
arrays, the MJX backend samples them inside its jitted episode):

* pushes: ``k = 1, 2, ...`` every ``push_every_s``; push ``k`` starts at
  :math:`k\,T_{every} + u_k J` (``J`` = ``push_jitter_s``, :math:`u_k \sim U(0,1)`)
  and lasts ``push_s``; its force is horizontal, of magnitude
  :math:`U(F_{lo}, F_{hi})` in a direction :math:`U(0, 2\pi)`, on the torso.
  Given as ``push_dv_mps`` (the same strength on every robot), a push is the
  velocity change :math:`\Delta v` its impulse gives the robot's whole mass
  :math:`M` (the model's, unperturbed): :math:`F = M\,\Delta v / T_{push}`,
  converted once per robot by :meth:`PerturbConfig.in_newtons` (10 N for 0.1 s
  is 0.137 m/s on the 7.3 kg QRIO, 0.318 m/s on the 3.15 kg OP3).
* sensor noise: :math:`o_t \leftarrow o_t + \sigma_o\,\epsilon_t` on the
  normalised observation, :math:`\epsilon_t = N(0, I)` from ``fold_in(k_obs, t)``.
  With ``noise_drawn`` each world's :math:`\sigma_o` is :math:`U(0, \sigma)` (from
  ``fold_in(key, NOISE_TAG)``), so that some worlds are all but noise-free.
* initial joint noise: :math:`q_0 \leftarrow q_0 + \sigma_q\,N(0, I)` (rad).
* friction: every geom's sliding friction times one :math:`U(lo, hi)`.
* link masses: body ``b``'s mass and inertia times :math:`U(lo, hi)`, drawn
  per body; its centre of mass moved by :math:`N(0, \sigma_c^2 I)` (m).
* motor strength: each position actuator's gain :math:`k_p` (and its force
  limit) times :math:`U(lo, hi)`, per actuator.
* action latency: with probability ``delay_p`` the episode applies every
  target one control step late.

A curriculum scales all of them by ``scale`` in ``[0, 1]``: magnitudes and
standard deviations times ``scale``, ranges shrunk towards 1 (or towards
their lower end for forces). With ``apart_share > 0`` that share of the
worlds (a Bernoulli draw from ``fold_in(key, MIX_TAG)``) has each of the
seven kinds (pushes, sensor noise, start pose, friction, masses with their
centres of mass, motor strength, latency) present apart, with probability
1/2: its scale is :math:`s\,b_k`, :math:`b_k \sim \mathrm{Bernoulli}(1/2)`; the
other worlds have all of them. Evolution then also sees worlds with some
perturbations and not others (a walker of worlds that are all noisy may
rely on the noise: CHANGELOG.md, 0.2.0).

``scale`` may also be a vector of one scale per kind, in the order of
:data:`MIX_KINDS`: :func:`apart_scales` makes the walker check's worlds with it:
half of them with every kind the config has, half with one kind alone, as
the robustness table's worlds are.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp

from gaitevo.schema import finite, param, require


@dataclasses.dataclass(frozen=True)
class PerturbConfig:
    """What each episode's world may do to the walker (config ``episode.perturb``)."""

    push_n: tuple[float, float] = param((0.0, 0.0), "N", "range of each push's force (or "
                                        "push_dv_mps)")
    push_dv_mps: tuple[float, float] = param((0.0, 0.0), "m/s", "range of each push as the "
                                             "velocity change its impulse gives the robot's "
                                             "whole mass: the same on every robot (instead "
                                             "of push_n)")
    push_s: float = param(0.1, "s", "length of a push")
    push_every_s: float = param(2.0, "s", "interval between pushes (the first at this time)")
    push_jitter_s: float = param(0.0, "s", "each push starts up to this much late (uniform)")
    sensor_noise: float = param(0.0, "", "std of noise on the normalised observation")
    init_noise_rad: float = param(0.0, "rad", "std of noise on the initial joint angles")
    friction: tuple[float, float] = param((1.0, 1.0), "", "range of the friction scale")
    mass: tuple[float, float] = param((1.0, 1.0), "", "range of each link's mass scale")
    com_m: float = param(0.0, "m", "std of each link's centre-of-mass offset")
    motor_strength: tuple[float, float] = param((1.0, 1.0), "", "range of each motor's kp scale")
    delay_p: float = param(0.0, "", "probability of one control step of action latency")
    noise_drawn: bool = param(False, "", "each world's sensor noise std drawn from U(0, "
                              "sensor_noise) (false: sensor_noise in every noisy world)")
    apart_share: float = param(0.0, "", "share of the worlds in which each kind of perturbation "
                               "(pushes, noise, start pose, friction, masses, motors, latency) "
                               "is present apart, with probability 1/2 (the others: all of them)")

    #: keys of which a config gives one: a mapping (a YAML file, ``--set``, a run
    #: folder of gaitevo 0.3) that sets one turns the others off
    ALTERNATIVES = (("push_n", "push_dv_mps"),)

    def check(self):
        lo, hi = self.push_n
        require(finite(lo, hi) and 0 <= lo <= hi <= 1e4, "push_n", "must be 0 <= lo <= hi <= 1e4")
        lo, hi = self.push_dv_mps
        require(finite(lo, hi) and 0 <= lo <= hi <= 100, "push_dv_mps",
                "must be 0 <= lo <= hi <= 100")
        require(self.push_n[1] == 0 or hi == 0, "push_dv_mps",
                "give pushes in newtons (push_n) or as a velocity change (push_dv_mps), not both")
        require(finite(self.push_s) and 0 < self.push_s <= 10, "push_s", "must be in (0, 10]")
        require(finite(self.push_every_s) and self.push_s < self.push_every_s <= 1e3,
                "push_every_s", "must be longer than push_s (and at most 1000)")
        require(finite(self.push_jitter_s) and 0 <= self.push_jitter_s
                <= self.push_every_s - self.push_s, "push_jitter_s",
                "must be in [0, push_every_s - push_s]")
        require(finite(self.sensor_noise) and 0 <= self.sensor_noise <= 10, "sensor_noise",
                "must be in [0, 10]")
        require(finite(self.init_noise_rad) and 0 <= self.init_noise_rad <= 1, "init_noise_rad",
                "must be in [0, 1]")
        require(finite(self.com_m) and 0 <= self.com_m <= 0.1, "com_m", "must be in [0, 0.1]")
        require(finite(self.delay_p) and 0 <= self.delay_p <= 1, "delay_p", "must be in [0, 1]")
        require(finite(self.apart_share) and 0 <= self.apart_share <= 1, "apart_share",
                "must be in [0, 1]")
        for name in ("friction", "mass", "motor_strength"):
            lo, hi = getattr(self, name)
            require(finite(lo, hi) and 0 < lo <= hi <= 10, name, "must be 0 < lo <= hi <= 10")

    @property
    def pushes(self) -> bool:
        return self.push_n[1] > 0 or self.push_dv_mps[1] > 0

    def in_newtons(self, mass_kg: float) -> "PerturbConfig":
        """This config with ``push_dv_mps`` turned into ``push_n`` for a robot of
        ``mass_kg``: :math:`F = M \\Delta v / T_{push}` (float64, so that a push of
        ``k / M`` m/s is ``k`` N to the last bit); itself if it has none."""
        if self.push_dv_mps[1] <= 0:
            return self
        return dataclasses.replace(
            self, push_dv_mps=(0.0, 0.0),
            push_n=tuple(float(v) * float(mass_kg) / float(self.push_s) for v in self.push_dv_mps))

    @property
    def model_varies(self) -> bool:
        """Whether an episode's physics model differs from the robot's own."""
        return (self.friction != (1.0, 1.0) or self.mass != (1.0, 1.0) or self.com_m > 0
                or self.motor_strength != (1.0, 1.0))


class Draw(NamedTuple):
    """One episode's perturbations (arrays; batched ``[E, ...]`` for E episodes).

    Attributes:
      init_dq: ``float[J]`` initial joint offsets, rad.
      friction: ``float[]`` friction scale.
      mass: ``float[nbody]`` mass (and inertia) scale per body.
      com: ``float[nbody, 3]`` centre-of-mass offset per body, m (body frame).
      kp: ``float[nu]`` actuator gain scale.
      push_t0: ``float[P]`` start of each push, s.
      push_f: ``float[P, 2]`` horizontal force of each push, N.
      delay: ``bool[]`` whether targets apply one control step late.
      k_obs: key of the sensor noise (``fold_in(k_obs, t)`` at step ``t``).
      obs_scale: ``float[]`` sensor noise std (the curriculum's share of it).
    """

    init_dq: jax.Array
    friction: jax.Array
    mass: jax.Array
    com: jax.Array
    kp: jax.Array
    push_t0: jax.Array
    push_f: jax.Array
    delay: jax.Array
    k_obs: jax.Array
    obs_scale: jax.Array


def n_pushes(cfg: PerturbConfig, episode_s: float) -> int:
    """How many push slots an episode of ``episode_s`` seconds has."""
    return int(episode_s / cfg.push_every_s) + 1


def _range(key, shape, span, scale, toward_low: bool = False):
    """``U(lo, hi)`` shrunk by ``scale`` towards 1 (or towards ``lo``); a scale above
    1 (the curriculum's ``perturb_max``) widens it, its low end kept at ``lo / 2``
    or above (a friction or mass scale stays positive). ``span``: the range's
    :func:`strengths` (``lo, hi - lo`` toward the low end; ``lo - 1, hi - 1, lo / 2``
    else)."""
    u = jax.random.uniform(key, shape)
    if toward_low:
        lo, width = span
        return scale * (lo + u * width)
    lo_1, hi_1, half = span
    lo_s, hi_s = jnp.maximum(1 + scale * lo_1, half), 1 + scale * hi_1
    return lo_s + u * (hi_s - lo_s)


#: the entries of :func:`strengths`, in order
STRENGTHS = ("push_lo", "push_width", "push_every_s", "push_jitter_s", "init_noise_rad",
             "friction_lo_1", "friction_hi_1", "friction_half", "mass_lo_1", "mass_hi_1",
             "mass_half", "motor_lo_1", "motor_hi_1", "motor_half", "com_m", "delay_p",
             "sensor_noise", "noise_drawn", "apart_share")


def strengths(cfg: PerturbConfig):
    """``float32[len(STRENGTHS)]``: the numbers :func:`draw` takes of ``cfg``, each
    computed in float64 and rounded once (as a Python constant in a jitted
    function is), so that one compiled sampler draws every config's worlds and
    draws them as a sampler compiled for the config would, bit for bit."""
    import numpy as np

    def span(lo_hi):
        lo, hi = (float(v) for v in lo_hi)
        return lo - 1, hi - 1, lo / 2
    lo, hi = (float(v) for v in cfg.push_n)
    return np.array((lo, hi - lo, cfg.push_every_s, cfg.push_jitter_s, cfg.init_noise_rad,
                     *span(cfg.friction), *span(cfg.mass), *span(cfg.motor_strength),
                     cfg.com_m, cfg.delay_p, cfg.sensor_noise, float(cfg.noise_drawn),
                     cfg.apart_share), np.float64).astype(np.float32)


#: ``fold_in`` tag of the key that says which kinds a world has (``apart_share > 0``)
MIX_TAG = 0x6D6978

#: ``fold_in`` tag of the key of a world's noise strength (``noise_drawn``)
NOISE_TAG = 0x6E6F69

#: the kinds ``apart_share`` draws apart, in the order of their Bernoulli draws
MIX_KINDS = ("push", "noise", "init", "friction", "mass", "motor", "delay")


def draw(key, cfg: PerturbConfig, n_joints: int, n_body: int, n_act: int, episode_s: float,
         scale=1.0) -> Draw:
    """The perturbations of one episode from its ``key`` (jit- and vmap-able); pushes
    in newtons (:meth:`PerturbConfig.in_newtons` first)."""
    _in_newtons(cfg)
    return _draw(key, strengths(cfg), n_pushes(cfg, episode_s), n_joints, n_body, n_act, scale)


def _in_newtons(cfg: PerturbConfig) -> None:
    """Refuse a config whose pushes are still a velocity change (a programming error)."""
    if cfg.push_dv_mps[1] > 0:
        raise ValueError("push_dv_mps: turn it into newtons for the robot first "
                         "(PerturbConfig.in_newtons; make_problem does)")


def _draw(key, st, P: int, n_joints: int, n_body: int, n_act: int, scale=1.0) -> Draw:
    """:func:`draw` of the config whose :func:`strengths` are ``st`` (an array, traced
    or not) with ``P`` push slots."""
    st = dict(zip(STRENGTHS, jnp.asarray(st, jnp.float32)))
    k = jax.random.split(key, 10)
    scale = jnp.asarray(scale, jnp.float32)
    s = {name: scale[..., i] for i, name in enumerate(MIX_KINDS)} if scale.ndim else \
        dict.fromkeys(MIX_KINDS, scale)
    # each world's kinds (apart_share > 0); at 0 every kind is on (u >= 0), the
    # worlds of before bit for bit
    u = jax.random.uniform(jax.random.fold_in(key, MIX_TAG), (len(MIX_KINDS) + 1,))
    on = (u[1:] < 0.5) | (u[0] >= st["apart_share"])
    s = {name: jnp.where(on[i], s[name], 0.0) for i, name in enumerate(MIX_KINDS)}
    slot = jnp.arange(1, P + 1, dtype=jnp.float32) * st["push_every_s"]
    t0 = slot + st["push_jitter_s"] * jax.random.uniform(k[0], (P,))
    mag = _range(k[1], (P,), (st["push_lo"], st["push_width"]), s["push"], toward_low=True)
    ang = jax.random.uniform(k[2], (P,), maxval=2 * jnp.pi)

    def span(name):
        return st[f"{name}_lo_1"], st[f"{name}_hi_1"], st[f"{name}_half"]
    noise_u = jax.random.uniform(jax.random.fold_in(key, NOISE_TAG))
    return Draw(
        init_dq=s["init"] * st["init_noise_rad"] * jax.random.normal(k[3], (n_joints,)),
        friction=_range(k[4], (), span("friction"), s["friction"]),
        mass=_range(k[5], (n_body,), span("mass"), s["mass"]),
        com=s["mass"] * st["com_m"] * jax.random.normal(k[6], (n_body, 3)),
        kp=_range(k[7], (n_act,), span("motor"), s["motor"]),
        push_t0=t0, push_f=jnp.stack([mag * jnp.cos(ang), mag * jnp.sin(ang)], axis=-1),
        delay=jax.random.uniform(k[8], ()) < st["delay_p"] * s["delay"],
        k_obs=k[9], obs_scale=s["noise"] * st["sensor_noise"] * jnp.where(
            st["noise_drawn"] > 0, noise_u, 1.0))


def present_kinds(cfg: PerturbConfig) -> tuple[str, ...]:
    """The kinds of :data:`MIX_KINDS` that ``cfg`` perturbs at all."""
    has = {"push": cfg.pushes, "noise": cfg.sensor_noise > 0, "init": cfg.init_noise_rad > 0,
           "friction": cfg.friction != (1.0, 1.0),
           "mass": cfg.mass != (1.0, 1.0) or cfg.com_m > 0,
           "motor": cfg.motor_strength != (1.0, 1.0), "delay": cfg.delay_p > 0}
    return tuple(k for k in MIX_KINDS if has[k])


def apart_scales(cfg: PerturbConfig, worlds: int, scale: float = 1.0, per_kind=None):
    """``float[worlds, len(MIX_KINDS)]``: per-kind scales of ``worlds`` worlds, the
    even ones with all the kinds ``cfg`` has (:func:`present_kinds`) at
    ``scale``, the odd ones with one of them alone, the kinds taking turns
    (world ``2 i + 1`` has kind ``i mod n``): the robustness table's two sorts
    of world, at ``cfg``'s strengths (numpy; :func:`draw` takes a row as its
    ``scale``). ``per_kind`` (``float[len(MIX_KINDS)]``, :func:`table_scales`): each
    kind at its own scale instead, the kinds at 0 left out."""
    import numpy as np
    kinds = present_kinds(cfg)
    if per_kind is not None:
        kinds = tuple(k for k in kinds if per_kind[MIX_KINDS.index(k)] > 0)
    level = np.full(len(MIX_KINDS), scale, np.float32) if per_kind is None else \
        np.asarray(per_kind, np.float32)
    out = np.zeros((worlds, len(MIX_KINDS)), np.float32)
    for w in range(worlds if kinds else 0):  # a neutral config: the robot's own worlds
        on = [MIX_KINDS.index(k) for k in
              (kinds if w % 2 == 0 else kinds[(w // 2) % len(kinds):][:1])]
        out[w, on] = level[on]
    return out


#: The robustness table's worlds, all at once (:data:`gaitevo.analysis.robustness.KINDS`
#: names each kind's text; a test holds the two the same): the strengths a robust
#: walker is measured at, milder than the default episodes' (noise 0.12, start pose
#: 0.025 rad, friction x0.6-1.4, masses x0.85-1.15 with 5 mm centre-of-mass offsets;
#: pushes of up to 0.2 m/s where the table's are all 0.14 m/s).
TABLE_WORLD = PerturbConfig(push_dv_mps=(0.14, 0.14), push_s=0.1, push_every_s=2.0,
                            push_jitter_s=1.0, sensor_noise=0.1, init_noise_rad=0.02,
                            friction=(0.7, 1.3), mass=(0.9, 1.1), motor_strength=(0.9, 1.1))


def table_scales(cfg: PerturbConfig, mass_kg: float, table: PerturbConfig = TABLE_WORLD):
    """``float32[len(MIX_KINDS)]``: each kind's scale of ``cfg``'s ranges (pushes in
    newtons, as :meth:`PerturbConfig.in_newtons` gives them for a robot of
    ``mass_kg``) that draws ``table``'s strengths: a push's velocity change, the
    noise's and start pose's std, the largest departure from 1 of friction, mass and
    motor ranges (a kind of several numbers takes the largest of their ratios, so
    the scaled world is at least as hard as ``table``'s in each: the masses' scale
    also scales ``cfg``'s centre-of-mass offsets, which ``table`` has none of). 0
    for a kind ``table`` has not or ``cfg`` cannot reach (no such range at all).
    Pushes: a scale of ``cfg``'s range reaches ``table``'s largest push, but where
    ``table``'s pushes are all of one size (the table's 0.14 m/s, which no scale of a
    range from 0 draws) it is at least 1, ``cfg``'s own (measured on a walker of the
    default episodes: 90 % of the table's all-at-once worlds with those pushes, 92 %
    with the table's, 96 % with pushes of up to 0.14 m/s); their timing stays
    ``cfg``'s."""
    import numpy as np

    def ratio(t, e):
        return 0.0 if e <= 0 or t <= 0 else float(t) / float(e)

    def dev(lo_hi):
        return max(abs(float(lo_hi[0]) - 1), abs(float(lo_hi[1]) - 1))
    table = table.in_newtons(mass_kg)
    impulse = float(cfg.push_n[1]) * float(cfg.push_s)  # N s: the velocity change's
    push = ratio(float(table.push_n[1]) * float(table.push_s), impulse)
    if push and table.push_n[0] >= table.push_n[1]:  # pushes of one size
        push = max(push, 1.0)
    out = {"push": push,
           "noise": ratio(table.sensor_noise, cfg.sensor_noise),
           "init": ratio(table.init_noise_rad, cfg.init_noise_rad),
           "friction": ratio(dev(table.friction), dev(cfg.friction)),
           "mass": 0.0 if dev(cfg.mass) <= 0 else max(
               ratio(dev(table.mass), dev(cfg.mass)), ratio(table.com_m, cfg.com_m)),
           "motor": ratio(dev(table.motor_strength), dev(cfg.motor_strength)),
           "delay": ratio(table.delay_p, cfg.delay_p)}
    return np.array([out[k] for k in MIX_KINDS], np.float32)


@functools.lru_cache(maxsize=8)
def _shared(P: int, sizes: tuple):
    n_joints, n_body, n_act = sizes
    return jax.jit(jax.vmap(lambda k, s, st: _draw(k, st, P, n_joints, n_body, n_act, s),
                            in_axes=(0, 0, None)))


@functools.lru_cache(maxsize=32)
def _batched(cfg: PerturbConfig, sizes: tuple):
    return jax.jit(jax.vmap(lambda k, s: draw(k, cfg, *sizes, scale=s)))


def draws(keys, cfg: PerturbConfig, sizes: tuple, scale=None) -> Draw:
    """:func:`draw` of each of ``keys[E]`` at ``scale[E]`` (or per kind,
    ``scale[E, len(MIX_KINDS)]``; default 1); ``sizes``: ``Problem.draw_sizes``.

    Worlds at full strength or none (every scale 0 or 1: a robustness table's, the
    walker check's) are drawn by one program per sizes and number of pushes for
    the process, the config's :func:`strengths` its argument: a table's eight
    kinds of world compile once. A curriculum's fractional scales are drawn by a
    program compiled for the config, its strengths constants: XLA contracts and
    reorders the arithmetic of constants (fused multiply-adds), which moves the
    last bits where a scale is not 0 or 1, so this keeps every search's worlds
    those of before, bit for bit; at 0 and 1 both programs draw the same (a
    test holds them so)."""
    import numpy as np
    _in_newtons(cfg)
    scale = np.ones(len(keys), np.float32) if scale is None else \
        np.asarray(scale, np.float32)
    n_joints, n_body, n_act, episode_s = sizes
    if np.all((scale == 0) | (scale == 1)):
        return _shared(n_pushes(cfg, episode_s), (n_joints, n_body, n_act))(
            keys, jnp.asarray(scale), jnp.asarray(strengths(cfg)))
    return _batched(cfg, tuple(sizes))(keys, jnp.asarray(scale))


def is_neutral(cfg: PerturbConfig) -> bool:
    """Whether ``cfg`` perturbs nothing: every :func:`draw` is then the same."""
    return not present_kinds(cfg)


def neutral_draws(cfg: PerturbConfig, n: int, n_joints: int, n_body: int, n_act: int,
                  episode_s: float) -> Draw:
    """What :func:`draw` returns for ``n`` episodes when :func:`is_neutral`, as
    numpy arrays (no keys, nothing to compile): no offsets, unit scales, zero
    forces, no latency. ``k_obs`` is ``None`` (there is no sensor noise)."""
    import numpy as np
    P = n_pushes(cfg, episode_s)
    slot = np.arange(1, P + 1, dtype=np.float32) * np.float32(cfg.push_every_s)
    return Draw(init_dq=np.zeros((n, n_joints), np.float32),
                friction=np.ones(n, np.float32), mass=np.ones((n, n_body), np.float32),
                com=np.zeros((n, n_body, 3), np.float32), kp=np.ones((n, n_act), np.float32),
                push_t0=np.broadcast_to(slot, (n, P)).copy(),
                push_f=np.zeros((n, P, 2), np.float32), delay=np.zeros(n, bool), k_obs=None,
                obs_scale=np.zeros(n, np.float32))


def push_force(xp, t_s, push_t0, push_f, push_s: float):
    """Horizontal force ``[..., 2]`` (N) at time ``t_s``: the sum of the pushes
    whose window ``[t0, t0 + push_s)`` holds it (numpy or jax.numpy)."""
    on = (t_s >= push_t0) & (t_s < push_t0 + push_s)
    return xp.sum(xp.where(on[..., None], push_f, 0.0), axis=-2)


def obs_noise(k_obs, t, n_obs: int):
    """Sensor noise of step ``t``: ``N(0, I)`` of shape ``[n_obs]`` (before ``obs_scale``)."""
    return jax.random.normal(jax.random.fold_in(k_obs, t), (n_obs,))

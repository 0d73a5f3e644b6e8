"""The population rollout on real MJX and native MuJoCo physics."""

import dataclasses

import jax
import numpy as np
import pytest

from gaitevo.policy import PolicyConfig, init_params
from gaitevo.reference.normative import normative_reference
from gaitevo.robot import PhysicsConfig
from gaitevo.rollout import EpisodeConfig, FallConfig, PerturbConfig, make_evaluator, make_problem
from gaitevo.rollout.replay import replay
from conftest import NEEDS_WARP

# MJX's Newton can freeze in LAPACK on a CPU: fail, not hang; one xdist worker runs the
# module, so its MJX program (the module's evaluator) compiles once
pytestmark = [pytest.mark.timeout(600), pytest.mark.xdist_group("rollout")]


@pytest.fixture(scope="module")
def ref(robot):
    return normative_reference(robot)


#: Physics where float32 MJX and float64 MuJoCo agree: CG stopped after the
#: model's 2 iterations lands somewhere different in MJX and in MuJoCo's C
#: (falls 7 control steps and 9 cm apart); with 20 iterations (10 line search)
#: they fall within one control step of each other and travel within 1 cm.
AGREEING = PhysicsConfig(solver="cg", iterations=20, ls_iterations=10)
#: The MJX tests share this one episode (one compiled program): 1.2 s, no
#: distance guard (the no-correction controller falls at about 1.1 s).
FREE = EpisodeConfig(duration_s=1.2, fall=FallConfig(max_lag_m=float("inf")))


#: The controller of the module's problem has a gait-phase rate output
#: (``phase_rate``) and the phase-gated velocity inputs (``phase_velocity``), and is
#: mirror-symmetric (``symmetric``: its searched weights expanded to the network's), so
#: each test below holds for them on both backends; the controllers without
#: them are in tests/test_robust.py.
RATE = PolicyConfig(phase_rate=0.3, velocity=True, phase_velocity=True, symmetric=True)


@pytest.fixture(scope="module")
def problem(robot, ref):
    return make_problem(robot, ref, FREE, policy=RATE, physics=AGREEING)


def population(pb, n, sigma, seed=0):
    rng = np.random.default_rng(seed)
    base = init_params(pb.policy, pb.n_obs, rng, sizes=pb.param_sizes)
    P = base + sigma * rng.normal(size=(n, pb.n_params)).astype(np.float32)
    P[0] = base  # the "no correction" controller
    return P.astype(np.float32)


#: Every MJX evaluation here is of N controllers: one shape, one compile.
N = 8


@pytest.fixture(scope="module")
def adversarial(problem):
    P = population(problem, N, 0.5)
    P[1] = 1e6
    P[2] = np.nan
    P[3, ::2] = -1e6
    P[4] = np.inf
    return P


@pytest.fixture(scope="module")
def mjx_eval(problem):
    return make_evaluator(problem, ("duration", "modification", "progress"), backend="mjx")


@pytest.fixture(scope="module")
def native_eval(problem):
    return make_evaluator(problem, ("duration", "modification", "progress"), backend="native")


def test_zero_correction_replays_reference_exactly(robot, ref):
    """Targets equal the reference: same fall, same distance as the open-loop replay."""
    problem = make_problem(robot, ref, EpisodeConfig(duration_s=1.2),
                           physics=PhysicsConfig(solver="cg"), backend="native")
    F, d = make_evaluator(problem, backend="native")(population(problem, 1, 0.0),
                                                     jax.random.key(0))
    assert d["mean_correction_rad"][0] == 0.0
    r = replay(ref, robot, duration_s=problem.n_steps * problem.dt, solver="cg")
    assert r.fell and d["fell"][0] == 1.0
    assert d["duration_s"][0] == pytest.approx(r.fall_time_s, abs=1e-9)
    assert d["distance_m"][0] == pytest.approx(r.distance_m, abs=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["native", "mjx"])
def test_adversarial_weights_give_finite_objectives(backend, adversarial, mjx_eval, native_eval):
    ev = mjx_eval if backend == "mjx" else native_eval
    F, d = ev(adversarial, jax.random.key(1))
    assert F.shape == (8, 3) and np.all(np.isfinite(F))
    for v in d.values():
        assert np.all(np.isfinite(v))
    # NaN/inf weights correct nothing (the NaN guard) and so replay the reference.
    np.testing.assert_allclose(F[2], F[0], atol=1e-6)
    # Duration is a fraction in [0, 1]; modification within the bound.
    assert np.all((-F[:, 0] >= 0) & (-F[:, 0] <= 1))
    assert np.all(F[:, 1] <= PolicyConfig().max_delta_rad + 1e-6)


def test_mjx_deterministic_and_agrees_with_native(robot, ref, problem, mjx_eval, native_eval):
    P = population(problem, N, 0.02, seed=3)
    F1, d1 = mjx_eval(P, jax.random.key(5))
    F2, d2 = mjx_eval(P, jax.random.key(5))
    np.testing.assert_array_equal(F1, F2)
    Fc, dc = native_eval(P, jax.random.key(5))
    Fn2, _ = native_eval(P, jax.random.key(5))
    np.testing.assert_array_equal(Fc, Fn2)
    # Agreement (AGREEING physics): within one control step and 2 cm (the
    # episode has no distance guard, so they fall freely).
    pb, Fm, dm = problem, F1, d1
    assert dm["fell"].sum() >= 2  # the comparison includes falls
    assert np.max(np.abs(dm["duration_s"] - dc["duration_s"])) <= pb.dt + 1e-6
    assert np.max(np.abs(dm["distance_m"] - dc["distance_m"])) < 0.02
    np.testing.assert_allclose(Fm[:, :2], Fc[:, :2], atol=0.02)  # duration, modification


@pytest.mark.parametrize("backend", ["native", "mjx"])
def test_fallen_individuals_are_frozen(problem, backend, mjx_eval, native_eval):
    """Stats of an individual that fell stop changing: a longer episode (a longer
    horizon of the same episode) gives the same."""
    ev = mjx_eval if backend == "mjx" else native_eval
    pb, out = problem, []
    for horizon in (57, pb.n_steps):
        st = ev.host_stats(population(pb, N, 0.0), jax.random.key(0), horizon=horizon)
        st = jax.tree_util.tree_map(lambda a: a[:, 0], st)  # one trial each
        out.append(st)
        # Both backends stop at the fall (mjx: once the whole batch has fallen).
        assert ev.last_physics_steps == N * int(st.alive_steps[0] + 1) * pb.substeps
    a, b = out
    assert a.fell[0] == 1 and a.alive_steps[0] < 57
    for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


@pytest.mark.parametrize("backend", ["native"])
def test_falling_behind_the_reference_is_a_fall(robot, ref, problem, backend, mjx_eval,
                                                native_eval):
    """With ``max_lag_m``, an episode ends the step the root falls that far
    behind the reference's expected travel (a standing robot is not walking).
    (MJX applies the same test, :func:`gaitevo.rollout.logic.fallen`; its falls
    behind the pace agree with native ones in tests/test_robust.py.)"""
    P = population(problem, N, 0.02, seed=1)
    free = (mjx_eval if backend == "mjx" else native_eval).host_stats(P, jax.random.key(0))
    out = {float("inf"): (problem, jax.tree_util.tree_map(lambda a: a[:, 0], free))}
    for lag in (0.05,):
        pb = make_problem(robot, ref, dataclasses.replace(FREE, fall=FallConfig(max_lag_m=lag)),
                          policy=RATE, physics=AGREEING)
        st = make_evaluator(pb, backend=backend).host_stats(P, jax.random.key(0))
        out[lag] = (pb, jax.tree_util.tree_map(lambda a: a[:, 0], st))
    pb, st = out[0.05]
    free = out[float("inf")][1]
    assert np.all(st.fell == 1)
    assert np.all(st.alive_steps < free.alive_steps)
    t = st.alive_steps.astype(int)  # the step it fell in
    lag_at_fall = pb.ref_x[t] - np.asarray(st.distance_m)
    assert np.all(lag_at_fall > 0.05)


def test_domain_randomisation_changes_physics(robot, ref):
    """Trials are different worlds; a key gives the same worlds again."""
    pb = make_problem(robot, ref, EpisodeConfig(
        duration_s=1.0, trials=4, perturb=PerturbConfig(friction=(0.3, 1.5), mass=(0.8, 1.2),
                                                         init_noise_rad=0.02)))
    ev = make_evaluator(pb, ("duration", "modification"), backend="native")
    P = population(pb, 1, 0.0)
    a = ev.host_stats(P, jax.random.key(0))
    b = ev.host_stats(P, jax.random.key(0))
    c = ev.host_stats(P, jax.random.key(1))
    np.testing.assert_array_equal(a.distance_m, b.distance_m)  # same key, same worlds
    assert np.unique(a.distance_m).size == 4  # one controller, four worlds
    assert not np.array_equal(a.distance_m, c.distance_m)




def test_phase_rate_reads_the_reference_ahead_and_counts_as_modification(problem, native_eval):
    """A controller whose only output is a constant phase rate r = 0.15 (0.3 tanh of its
    bias): the reference is read 1.15 steps further each step, linearly between steps;
    its modification is |r| averaged with the six zero corrections; the walk differs
    from the reference's own."""
    from gaitevo.rollout.step import reference_at, tables
    T = tables(np, problem)
    assert T.q_ref.shape[0] == problem.ref_steps > problem.n_steps
    q, ph = reference_at(np, T, np.array([2.25, 0.0, 1e9]))
    np.testing.assert_allclose(q[0], 0.75 * T.q_ref[2] + 0.25 * T.q_ref[3], rtol=0, atol=1e-6)
    np.testing.assert_array_equal(q[1], T.q_ref[0])
    np.testing.assert_array_equal(q[2], T.q_ref[-1])  # held at the end
    P = population(problem, 2, 0.0)
    P[1, -1] = np.arctanh(0.5)  # the rate output's bias
    F, d = native_eval(P, jax.random.key(0))
    assert F[0, 1] == 0.0 and F[1, 1] == pytest.approx(0.15 / 7, abs=1e-6)
    assert d["distance_m"][1] != d["distance_m"][0]


@pytest.mark.slow
@NEEDS_WARP
def test_warp_and_mjx_jax_agree_on_a_short_episode(robot, ref):
    """MuJoCo Warp (``physics.impl: warp``; warp-lang also runs on a CPU) and MJX-JAX step
    the same episodes alike: four controllers near the no-correction one, 0.6 s with a
    push of 0.3 m/s every 0.2 s, the same falls to the control step and distances within
    1 mm (measured on the dev box's CPU: 3e-6 m apart without the pushes)."""
    ep = EpisodeConfig(duration_s=0.6, fall=FallConfig(max_lag_m=float("inf")),
                       perturb=PerturbConfig(push_dv_mps=(0.3, 0.3), push_every_s=0.2))
    pol = PolicyConfig()
    rng = np.random.default_rng(0)
    out = {}
    for impl in ("jax", "warp"):
        pb = make_problem(robot, ref, ep, policy=pol, backend="mjx",
                          physics=dataclasses.replace(AGREEING, impl=impl))
        if impl == "jax":
            P = (init_params(pol, pb.n_obs, rng)
                 + 0.02 * rng.normal(size=(4, pb.n_params))).astype(np.float32)
        F, d = make_evaluator(pb, backend="mjx")(P, jax.random.key(1))
        out[impl] = {k: np.asarray(v) for k, v in d.items()}
    j, w = out["jax"], out["warp"]
    assert np.all(np.abs(j["duration_s"] - w["duration_s"]) <= pb.dt + 1e-6)
    assert np.max(np.abs(j["distance_m"] - w["distance_m"])) < 1e-3, (j["distance_m"],
                                                                       w["distance_m"])


@pytest.mark.slow
@NEEDS_WARP
def test_warp_control_step_as_one_call_steps_as_its_physics_steps(robot, ref):
    """A control step's physics steps as one MuJoCo Warp call (the default) give what one
    call a physics step gives: the same episodes to the last bit (measured on the dev
    box's CPU), and not what twice the steps give (the fused call does step)."""
    from gaitevo.rollout import mjx_backend as MB
    ep = EpisodeConfig(duration_s=0.4, fall=FallConfig(max_lag_m=float("inf")),
                       perturb=PerturbConfig(push_dv_mps=(0.3, 0.3), push_every_s=0.2))
    pb = make_problem(robot, ref, ep, policy=PolicyConfig(), backend="mjx",
                      physics=PhysicsConfig(impl="warp"))
    assert pb.substeps > 1 and MB._warp_steps(pb.substeps) is not None
    rng = np.random.default_rng(0)
    P = (init_params(pb.policy, pb.n_obs, rng)
         + 0.02 * rng.normal(size=(4, pb.n_params))).astype(np.float32)
    out, default = {}, MB.FUSE_STEPS
    for fused in (True, False):
        MB.FUSE_STEPS = fused
        try:
            _, d = make_evaluator(pb, backend="mjx")(P, jax.random.key(1))
        finally:
            MB.FUSE_STEPS = default
        out[fused] = np.asarray(d["distance_m"])
    np.testing.assert_array_equal(out[True], out[False])
    double = dataclasses.replace(pb, substeps=2 * pb.substeps)  # twice the steps, one call
    _, d = make_evaluator(double, backend="mjx")(P, jax.random.key(1))
    assert np.max(np.abs(np.asarray(d["distance_m"]) - out[True])) > 1e-3


@pytest.mark.slow
@NEEDS_WARP
def test_warp_does_not_print_its_iteration_limits(robot, ref, capfd):
    """MuJoCo Warp prints a line from its kernels for every world and physics step whose
    solver stops at its iteration limit; with one iteration (most steps in contact reach
    it) a short episode prints none of them, and the model still warns of contact
    overflows."""
    from mujoco.mjx.third_party.mujoco_warp import OverflowType
    from gaitevo.rollout import mjx_backend as MB
    ep = EpisodeConfig(duration_s=0.2, fall=FallConfig(max_lag_m=float("inf")))
    pb = make_problem(robot, ref, ep, policy=PolicyConfig(), backend="mjx",
                      physics=PhysicsConfig(impl="warp", iterations=1, ls_iterations=1))
    warn = int(MB.put_model(pb)[0].opt._impl.warn_overflow)
    assert not warn & (OverflowType.ITERATIONS | OverflowType.LS_ITERATIONS)
    assert warn & OverflowType.NARROWPHASE and warn & OverflowType.NEFC
    capfd.readouterr()
    P = init_params(pb.policy, pb.n_obs, np.random.default_rng(0))[None].astype(np.float32)
    _, d = make_evaluator(pb, backend="mjx")(P, jax.random.key(1))
    assert np.all(np.asarray(d["duration_s"]) > 0.1)
    out = capfd.readouterr()
    assert "iterations limit reached" not in out.out + out.err


@NEEDS_WARP
def test_warp_step_modules_are_mujoco_warps():
    """The modules put_model compiles at once exist in this MJX (a renamed one would
    silently compile as the first step reaches it again)."""
    import importlib
    import warp as wp
    from gaitevo.rollout.mjx_backend import WARP_STEP_MODULES
    for name in WARP_STEP_MODULES:
        importlib.import_module(name)  # MJX's FFI module is loaded by each call, kernels or not
        assert name.endswith(".ffi") or wp.get_module(name).kernels, name


def test_the_curriculums_stride_scales_the_references_excursions(robot):
    """``curriculum.stride_start`` (Problem.stride_ramp): an episode of the first
    horizon sends the robot the stance plus that share of the reference's excursions,
    one of the full episode the reference itself, and so does one without a ramp."""
    from gaitevo.rollout.curriculum import CurriculumConfig, stride_ramp
    from gaitevo.reference.options import ReferenceOptions
    from gaitevo.rollout.step import stride_share
    # a stride the uncorrected robot walks out of the stance with for the first horizon
    # (1.2 s: at 0.5 leg lengths it falls at 1.24 s, at 0.8 at 1.02 s, its feet colliding)
    ref = normative_reference(robot, ReferenceOptions(stride_legs=0.5))
    ep = EpisodeConfig(duration_s=2.0, fall=FallConfig(max_lag_m=float("inf")))
    ramp = stride_ramp(CurriculumConfig(start_s=1.2, stride_start=0.5), 100, 0.02)
    assert ramp == (0.5, 60)
    assert stride_ramp(CurriculumConfig(start_s=None, stride_start=0.5), 100, 0.02) == ()
    pb = dataclasses.replace(make_problem(robot, ref, ep, backend="native"), stride_ramp=ramp)
    assert stride_share(np, pb, np.array([60, 80, 100, 130])).tolist() == [0.5, 0.75, 1, 1]
    P = init_params(pb.policy, pb.n_obs, np.random.default_rng(0))[None]  # no corrections
    q = ref.arrays.q
    lo, hi = pb.ctrl_lo, pb.ctrl_hi
    for p, h, share in ((pb, 60, 0.5), (pb, 100, 1.0), (dataclasses.replace(pb, stride_ramp=()),
                                                       60, 1.0)):
        sent = []
        make_evaluator(p, backend="native")(P, jax.random.key(0), horizon=h,
                                            on_step=lambda t, run, alive:
                                            sent.append(run.ctrl[0].copy()))
        sent = np.array(sent)
        want = np.clip(q[0] + share * (q[: len(sent)] - q[0]), lo, hi)
        assert len(sent) >= 55  # it stood up and walked out of the stance
        np.testing.assert_allclose(sent, want, atol=1e-5)
    assert np.ptp(want, axis=0).max() > 0.2  # the reference does move its joints


#: The default layout's observation mirrored by hand: roll, roll rate, yaw rate, yaw and
#: the sideways velocity change sign, the feet's touch swap, the phase moves half a cycle
#: (its sine and cosine change sign)
MIRROR_OBS = [(0, -1), (1, 1), (2, -1), (3, 1), (4, -1), (6, 1), (5, 1), (7, -1), (8, -1),
              (9, -1), (10, 1), (11, -1)]


@pytest.mark.parametrize("hidden", [(), (6,)])
def test_a_symmetric_controller_mirrors_its_corrections(robot, ref, hidden):
    """``controller.symmetric`` on the QRIO: about half the plain network's weights are
    searched (52 of 104 for twelve inputs and eight joints), and for any weights the
    corrections of the mirrored observation are the corrections mirrored: each left joint
    takes its right twin's and the other way round, roll signed (the QRIO's roll axes are
    mirrored, its pitch axes are not); the phase rate stays."""
    from gaitevo.policy import BALANCE_JOINTS, apply
    from gaitevo.rollout.step import weights
    plain = PolicyConfig(joints=BALANCE_JOINTS, velocity=True, hidden=hidden)
    sym = dataclasses.replace(plain, symmetric=True, phase_rate=0.2)
    pp = make_problem(robot, ref, FREE, policy=plain)
    pb = make_problem(robot, ref, FREE, policy=sym)
    assert pb.n_obs == 12
    if not hidden:
        assert (pp.n_params, pb.n_params) == (104, 52 + 13)  # and the rate's 13
    rng = np.random.default_rng(0)
    theta = rng.normal(size=(16, pb.n_params)).astype(np.float32)
    o = rng.normal(size=(16, 12)).astype(np.float32)
    mo = np.stack([g * o[:, i] for i, g in MIRROR_OBS], axis=1)
    w = weights(np, pb, theta)
    d, dm = apply(np, sym, w, o), apply(np, sym, w, mo)
    names = list(BALANCE_JOINTS)
    for j, n in enumerate(names):
        twin = names.index(("r_" if n.startswith("l_") else "l_") + n[2:])
        g = -1.0 if "roll" in n else 1.0
        np.testing.assert_allclose(dm[:, j], g * d[:, twin], rtol=0, atol=1e-5)
    np.testing.assert_allclose(dm[:, -1], d[:, -1], rtol=0, atol=1e-5)  # the rate
    assert np.abs(d[:, 0] - d[:, 4]).max() > 0.05  # the legs are not merely equal
    assert np.array_equal(weights(np, pp, theta[:, :0]), theta[:, :0])  # plain: as searched


def test_a_symmetric_controller_needs_every_twin_corrected(robot, ref):
    from gaitevo.errors import ConfigError
    pol = PolicyConfig(joints=("l_hip_pitch", "r_hip_pitch", "l_ankle_roll"), symmetric=True)
    with pytest.raises(ConfigError, match="controller.symmetric: l_ankle_roll is corrected "
                                          "but not its mirror twin r_ankle_roll"):
        make_problem(robot, ref, FREE, policy=pol)

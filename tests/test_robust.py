"""Randomised multi-episode evaluation and the curriculum: common random numbers,
determinism from the key, MJX and native implementing every perturbation alike, and a
curriculum that survives kill -9 and resume bit for bit."""

import json
import os
import signal
import subprocess
import sys

import jax
import numpy as np
import pytest
from conftest import ROOT

from gaitevo.policy import init_params
from gaitevo.reference.normative import normative_reference
from gaitevo.robot import PhysicsConfig
from gaitevo.rollout import EpisodeConfig, FallConfig, PerturbConfig, make_evaluator, make_problem

pytestmark = pytest.mark.timeout(900)

ALL = PerturbConfig(push_n=(20.0, 40.0), push_s=0.1, push_every_s=0.4, push_jitter_s=0.2,
                    sensor_noise=0.1, init_noise_rad=0.03, friction=(0.6, 1.4), mass=(0.8, 1.2),
                    com_m=0.005, motor_strength=(0.8, 1.2), delay_p=0.5)


#: The fields of a :class:`Draw` each kind of :data:`perturb.MIX_KINDS` sets.
KIND_FIELDS = {"push": ["push_f"], "noise": ["obs_scale"], "init": ["init_dq"],
               "friction": ["friction"], "mass": ["mass", "com"], "motor": ["kp"],
               "delay": ["delay"]}


def _same_draws(a, b, but=("k_obs",)):
    """Every field of two :class:`Draw` batches equal, bit for bit, but those named."""
    from gaitevo.rollout.perturb import Draw
    for name in Draw._fields:
        if name not in but:
            np.testing.assert_array_equal(np.asarray(getattr(a, name)),
                                          np.asarray(getattr(b, name)), err_msg=name)


def _population(pb, n, sigma, seed=0):
    rng = np.random.default_rng(seed)
    base = init_params(pb.policy, pb.n_obs, rng)
    return (base + sigma * rng.normal(size=(n, pb.n_params))).astype(np.float32)


def test_common_random_numbers_and_determinism(robot):
    ref = normative_reference(robot)
    pb = make_problem(robot, ref, EpisodeConfig(duration_s=1.5, trials=4, perturb=ALL,
                                                fall=FallConfig(max_lag_m=float("inf"))),
                      backend="native")
    ev = make_evaluator(pb, ("duration", "modification"), backend="native")
    P = _population(pb, 3, 0.3)
    P[1] = P[0]  # two controllers with equal weights
    key = jax.random.key(11)
    F, d = ev(P, key)
    np.testing.assert_array_equal(F[0], F[1])  # the same K worlds for everyone
    assert np.unique(d["distance_m"][0]).size == 4  # K different worlds
    F2, d2 = ev(P, key)
    np.testing.assert_array_equal(F, F2)  # deterministic from the key
    F3, _ = ev(P, jax.random.key(12))
    assert not np.array_equal(F, F3)  # a generation's key gives its own worlds


def test_neutral_draws_equal_the_sampled_ones(robot):
    """Without perturbations the native backend skips the jitted sampler: its
    constant draws must be exactly what the sampler returns (and a config that
    perturbs anything must still be sampled)."""
    from gaitevo.rollout import perturb as Pt
    ref = normative_reference(robot)
    pb = make_problem(robot, ref, EpisodeConfig(duration_s=1.5), backend="native")
    ev = make_evaluator(pb, ("duration", "modification"), backend="native")
    keys = jax.random.split(jax.random.key(3), 5)
    scale = np.array([1.0, 0.5, 0.0, 1.0, 0.2], np.float32)
    assert Pt.is_neutral(pb.episode.perturb)
    _same_draws(ev.impl.host_draws(keys, scale), ev.impl.draws(keys, scale))
    for field, value in (("push_n", (0.0, 1.0)), ("sensor_noise", 0.1), ("init_noise_rad", 0.01),
                         ("friction", (0.9, 1.0)), ("com_m", 0.001), ("delay_p", 0.1)):
        assert not Pt.is_neutral(PerturbConfig(**{field: value})), field


def test_a_kind_of_world_is_drawn_by_one_program_per_process(robot):
    """Native re-simulations of worlds at full strength or none (an evaluate, then an
    export's robustness table and its falls, the walker check) share one jitted
    sampler for every config, which draws exactly what ``vmap(draw)`` compiled for
    the config does; a curriculum's fractional scales get the config's own program,
    which draws what it did (a search's worlds those of before)."""
    import dataclasses

    from gaitevo.rollout import perturb as Pt
    ref = normative_reference(robot)

    def backend(perturb):
        pb = make_problem(robot, ref, EpisodeConfig(duration_s=1.5, perturb=perturb),
                          backend="native")
        return make_evaluator(pb, ("duration", "modification"), backend="native").impl

    keys = jax.random.split(jax.random.key(4), 6)
    whole = np.array([[1.0] * 7, [0.0] * 7, [1, 0, 1, 0, 1, 0, 1], [0, 1, 0, 1, 0, 1, 0],
                      [1.0] * 7, [0, 0, 0, 1, 0, 0, 0]], np.float32)
    part = np.array([1.0, 0.37, 0.0, 1.5, 0.2, 1.0], np.float32)
    first = backend(ALL)
    sizes = first.pb.draw_sizes
    kinds = [ALL, dataclasses.replace(ALL, friction=(0.9, 1.1)),
             PerturbConfig(push_n=(9, 9), push_every_s=ALL.push_every_s),
             dataclasses.replace(ALL, apart_share=0.5, noise_drawn=True, push_jitter_s=0.3)]
    first.draws(keys, whole)
    before, own = Pt._shared.cache_info(), Pt._batched.cache_info()
    got = [backend(k).draws(keys, whole) for k in kinds]
    assert Pt._shared.cache_info().misses == before.misses  # one program for them all
    assert Pt._batched.cache_info().misses == own.misses
    for k, g in zip(kinds, got):
        direct = jax.jit(jax.vmap(lambda kk, s: Pt.draw(kk, k, *sizes, scale=s)))(keys, whole)
        _same_draws(g, direct)
    assert not np.array_equal(got[0].friction, got[1].friction)
    a, b = first.draws(keys, part), backend(dataclasses.replace(ALL)).draws(keys, part)
    info = Pt._batched.cache_info()
    assert info.misses - own.misses <= 1 and info.hits - own.hits >= 1
    direct = jax.jit(jax.vmap(lambda k, s: Pt.draw(k, ALL, *sizes, scale=s)))(keys, part)
    _same_draws(a, b)
    _same_draws(a, direct)


def test_apart_share_draws_each_kind_apart():
    """apart_share = 0.5: half of the worlds have all seven kinds, the other half
    each kind with probability 1/2, independently of the others; where on it is
    exactly the all-on world's (same key), where off the robot's own (the
    neutral draw); apart_share = 0 draws no mask."""
    import dataclasses

    from gaitevo.rollout import perturb as Pt
    n = 4096
    keys = jax.random.split(jax.random.key(5), n)
    sizes, scale = (8, 12, 20, 6.0), np.full(n, 0.8, np.float32)
    on_all = Pt.draws(keys, ALL, sizes, scale)
    mixed = Pt.draws(keys, dataclasses.replace(ALL, apart_share=0.5), sizes, scale)
    neutral = Pt.neutral_draws(ALL, n, *sizes[:3], sizes[3])
    on, drawn = {}, np.ones(n, bool)
    for kind, names in KIND_FIELDS.items():
        got = [np.asarray(getattr(mixed, f)).reshape(n, -1) for f in names]
        full = [np.asarray(getattr(on_all, f)).reshape(n, -1) for f in names]
        off = [np.broadcast_to(np.asarray(getattr(neutral, f)).reshape(n, -1), g.shape)
               for f, g in zip(names, got)]
        is_on = np.all([np.all(g == f, axis=1) for g, f in zip(got, full)], axis=0)
        is_off = np.all([np.all(g == o, axis=1) for g, o in zip(got, off)], axis=0)
        differs = np.any([np.any(f != o, axis=1) for f, o in zip(full, off)], axis=0)
        assert np.all(is_on | is_off), kind  # every world: the kind's full draw or none
        on[kind] = is_on
        drawn &= differs
        share = (is_on & differs).sum() / differs.sum()
        assert 0.7 < share < 0.8, (kind, share)  # 1/2 + 1/2 * 1/2
    every = np.all([on[k] for k in KIND_FIELDS], axis=0)[drawn].mean()
    assert 0.47 < every < 0.55, every  # all seven: 1/2 + 1/2 * 2**-7
    both = (on["push"] & on["noise"])[drawn].mean()
    assert 0.59 < both < 0.66, both  # apart: 1/2 + 1/2 * 1/4
    np.testing.assert_array_equal(np.asarray(mixed.push_t0), np.asarray(on_all.push_t0))
    _same_draws(Pt.draws(keys, dataclasses.replace(ALL, apart_share=0.0), sizes, scale), on_all)


def test_noise_drawn_draws_each_worlds_noise_strength():
    """noise_drawn: each world's noise std is U(0, sensor_noise) at its scale,
    every other draw the same as without it."""
    import dataclasses

    from gaitevo.rollout import perturb as Pt
    keys = jax.random.split(jax.random.key(6), 2048)
    sizes, scale = (8, 12, 20, 6.0), np.full(2048, 0.5, np.float32)
    fixed = Pt.draws(keys, ALL, sizes, scale)
    drawn = Pt.draws(keys, dataclasses.replace(ALL, noise_drawn=True), sizes, scale)
    s = np.asarray(drawn.obs_scale) / (0.5 * ALL.sensor_noise)
    assert np.all((s >= 0) & (s < 1)) and 0.45 < s.mean() < 0.55 and (s < 0.1).mean() > 0.07
    np.testing.assert_allclose(np.asarray(fixed.obs_scale), 0.5 * ALL.sensor_noise)
    _same_draws(drawn, fixed, but=("k_obs", "obs_scale"))


def test_apart_scales_draw_the_tables_worlds():
    """Per-kind scales (the walker check's ``walker_apart`` worlds): a world of one
    kind has that kind's full draw (the same key's) and the robot's own for the
    others; a world of all of them, and a row of ones, is the scalar scale's
    world bit for bit; even worlds have all kinds, odd ones one kind in turn."""
    import dataclasses

    from gaitevo.rollout import perturb as Pt
    n, sizes = 64, (8, 12, 20, 6.0)
    keys = jax.random.split(jax.random.key(7), n)
    cfg = dataclasses.replace(ALL, delay_p=0.0)  # six kinds: no latency
    assert Pt.present_kinds(cfg) == ("push", "noise", "init", "friction", "mass", "motor")
    rows = Pt.apart_scales(cfg, n)
    assert rows.shape == (n, 7) and np.all(rows[:, Pt.MIX_KINDS.index("delay")] == 0)
    assert np.all(rows[0::2].sum(1) == 6) and np.all(rows[1::2].sum(1) == 1)
    assert np.all(rows[1::2].sum(0)[:6] >= 5)  # each kind alone in 5 or 6 of 32 worlds
    full = Pt.draws(keys, cfg, sizes)
    apart = Pt.draws(keys, cfg, sizes, rows)
    neutral = Pt.neutral_draws(cfg, n, *sizes[:3], sizes[3])
    fields = {k: v for k, v in KIND_FIELDS.items() if k != "delay"}
    for w in range(n):
        for i, (kind, names) in enumerate(fields.items()):
            want = full if w % 2 == 0 or (w // 2) % 6 == i else neutral
            for f in names:
                np.testing.assert_array_equal(np.asarray(getattr(apart, f))[w],
                                              np.asarray(getattr(want, f))[w], err_msg=kind)
    ones = Pt.draws(keys, cfg, sizes, np.ones((n, 7), np.float32))
    _same_draws(ones, full)
    # per kind at half strength: the scalar 0.5's worlds where all are on
    half = Pt.draws(keys, cfg, sizes, 0.5 * rows)
    scalar = Pt.draws(keys[0::2], cfg, sizes, np.full(n // 2, 0.5, np.float32))
    _same_draws(jax.tree_util.tree_map(lambda a: np.asarray(a)[0::2], half._replace(
        k_obs=None)), scalar._replace(k_obs=None))


def test_the_walker_checks_table_worlds_are_the_robustness_tables(robot):
    """``walker_strength: table``: each kind's scale of the default episodes' ranges
    draws the robustness table's worlds (its "all at once" text, parsed as the table
    parses it, is :data:`perturb.TABLE_WORLD`): noise 0.10, start pose 0.02 rad,
    friction x0.7-1.3, masses x0.9-1.1, motors x0.9-1.1 (pushes the episodes' own,
    up to 0.2 m/s: no scale of a range from 0 draws the table's 0.14 m/s every push),
    each kind alone in the odd worlds; a run folder without the key checks at full
    strength, as it was made."""
    import dataclasses

    from gaitevo.analysis.evaluate import parse_perturb
    from gaitevo.analysis.robustness import KINDS
    from gaitevo.rollout import perturb as Pt
    from gaitevo.rollout.problem import robot_mass
    from gaitevo.runner.config import RUN_FOLDER_DEFAULTS, Config
    assert Pt.TABLE_WORLD == PerturbConfig(**parse_perturb(KINDS["all at once"]))
    assert Config().walker_strength == "table" and \
        RUN_FOLDER_DEFAULTS["walker_strength"] == "full"
    ref = normative_reference(robot)
    pb = make_problem(robot, ref, EpisodeConfig(duration_s=1.0, perturb=Config().episode.perturb),
                      backend="native")
    p, mass = pb.episode.perturb, robot_mass(pb.model)  # pushes in newtons
    per = Pt.table_scales(p, mass)
    assert dict(zip(Pt.MIX_KINDS, np.round(per.astype(float), 4).tolist())) == {
        "push": 1.0, "noise": 0.8333, "init": 0.8, "friction": 0.75, "mass": 0.6667,
        "motor": 1.0, "delay": 0.0}
    n = 256
    rows = Pt.apart_scales(p, n, per_kind=per)
    assert np.all(rows[:, Pt.MIX_KINDS.index("delay")] == 0)
    assert np.all((rows[1::2] > 0).sum(1) == 1) and np.all((rows[0::2] > 0).sum(1) == 6)
    d = Pt.draws(jax.random.split(jax.random.key(3), n), p, pb.draw_sizes, rows)
    every = slice(0, None, 2)
    dv = np.hypot(*np.moveaxis(np.asarray(d.push_f)[every], -1, 0)) * p.push_s / mass
    assert dv.max() <= 0.2 + 1e-6 and dv.max() > 0.19
    np.testing.assert_allclose(np.asarray(d.obs_scale)[every], 0.1, rtol=1e-6)
    for f, (lo, hi) in (("friction", (0.7, 1.3)), ("mass", (0.9, 1.1)), ("kp", (0.9, 1.1))):
        v = np.asarray(getattr(d, f))[every]
        assert v.min() >= lo - 1e-6 and v.max() <= hi + 1e-6, f
        assert v.min() < lo + 0.03 and v.max() > hi - 0.03, f  # the whole range
    assert 0.018 < np.asarray(d.init_dq)[every].std() < 0.022
    # a config whose ranges are narrower than the table's is widened to it; a table
    # of pushes over a range from 0 scales the episodes' to its largest
    narrow = dataclasses.replace(p, friction=(0.85, 1.15))
    assert Pt.table_scales(narrow, mass)[Pt.MIX_KINDS.index("friction")] == pytest.approx(2.0)
    ranged = dataclasses.replace(Pt.TABLE_WORLD, push_dv_mps=(0.0, 0.14))
    assert Pt.table_scales(p, mass, ranged)[0] == pytest.approx(0.7)


@pytest.mark.slow
def test_mjx_and_native_implement_every_perturbation_alike(robot):
    """Every perturbation on at once (pushes with jittered timing, sensor and initial
    joint noise, friction, link masses and centres of mass, motor strength, action
    latency), K = 4 worlds (two of them with one kind alone, as the walker check's
    ``walker_apart`` worlds), falls behind the reference's pace on: MJX (float32) and
    MuJoCo's C (float64) see the same draws and agree within the solver's tolerance
    (converged CG, as in test_rollout), falls behind the pace included."""
    from gaitevo.rollout.perturb import apart_scales
    ref = normative_reference(robot)
    ep = EpisodeConfig(duration_s=1.0, trials=4, perturb=ALL,
                       fall=FallConfig(max_lag_m=0.03))
    phys = PhysicsConfig(solver="cg", iterations=20, ls_iterations=10)
    P = _population(make_problem(robot, ref, ep, physics=phys, backend="native"), 2, 0.02)
    out = {}
    for backend in ("native", "mjx"):
        pb = make_problem(robot, ref, ep, physics=phys, backend=backend)
        out[backend] = make_evaluator(pb, ("duration", "modification"), backend)(
            P, jax.random.key(3), scale=apart_scales(ALL, 16)[[0, 2, 1, 9]])  # all, all, push, mass
    (Fn, dn), (Fm, dm) = out["native"], out["mjx"]
    assert dn["fell"].sum() >= 1  # the comparison includes falls
    t = np.rint(dn["duration_s"] / pb.dt).astype(int)  # the step each fell in
    behind = (dn["fell"] == 1) & (pb.pace_x[np.minimum(t, pb.n_steps - 1)] - dn["distance_m"]
                                  > 0.03)
    assert behind.any()  # ... falls behind the pace among them
    assert np.max(np.abs(dm["duration_s"] - dn["duration_s"])) <= 3 * pb.dt + 1e-6
    both = (dn["fell"] == 0) & (dm["fell"] == 0)
    assert np.max(np.abs((dm["distance_m"] - dn["distance_m"])[both]), initial=0) < 0.02
    np.testing.assert_allclose(Fm, Fn, atol=0.05)
    # Worlds really differ: the same controller walks differently in each.
    assert np.unique(np.round(dn["distance_m"][0], 6)).size == 4


SMALL = ["--set", "population=8", "--set", "generations=8", "--set", "episode.duration_s=2.0",
         "--set", "checkpoint.every=2", "--set", "backend=native", "--set", "curriculum.start_s=0.4",
         "--set", "curriculum.grow=2", "--set", "episode.trials=2", "--set",
         "episode.perturb.sensor_noise=0.05", "--set", "episode.perturb.push_n=[0,10]",
         "--set", "curriculum.perturb_start=0.2", "--set", "stop_at_walker=false", "--quiet"]


def _cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "gaitevo", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=850, env=env)


@pytest.mark.slow
def test_curriculum_survives_kill_and_resume_bit_for_bit(tmp_path):
    full = tmp_path / "full"
    r = _cli("run", "configs/smoke.yaml", "--out", str(full), *SMALL)
    assert r.returncode == 0, r.stderr[-3000:]
    rows = [json.loads(x) for x in (full / "metrics.jsonl").read_text().splitlines()]
    horizons = [r["horizon_s"] for r in rows]
    assert horizons[0] == pytest.approx(0.4) and max(horizons) > 0.4  # it grew
    assert all(b >= a for a, b in zip(horizons, horizons[1:]))
    scales = [r["perturb_scale"] for r in rows]
    assert scales[0] == pytest.approx(0.2) and all(b >= a for a, b in zip(scales, scales[1:]))
    part = tmp_path / "part"
    # killed (SIGKILL) after a generation between two checkpoints, its curriculum mid-way
    r = _cli("run", "configs/smoke.yaml", "--out", str(part), *SMALL,
             env={**os.environ, "GAITEVO_TEST_KILL_AFTER": str(len(rows) // 2 + 1)})
    assert r.returncode == -signal.SIGKILL
    r = _cli("resume", str(part), "--quiet")
    assert r.returncode == 0, r.stderr[-3000:]
    got = [json.loads(x) for x in (part / "metrics.jsonl").read_text().splitlines()]
    keys = ("hypervolume", "best_duration_s", "best_distance_m", "horizon_s", "perturb_scale")
    assert [[x[k] for k in keys] for x in got] == [[x[k] for k in keys] for x in rows]
    with np.load(full / "front.npz") as a, np.load(part / "front.npz") as b:
        np.testing.assert_array_equal(a["X"], b["X"])
        np.testing.assert_array_equal(a["F"], b["F"])


CHECKED = ["--set", "population=8", "--set", "generations=40",
           "--set", "reference.duration_s=2.0", "--set", "walker_worlds=8",
           "--set", "walker_share=0.5", "--set", "checkpoint.every=1", "--set", "export=false",
           "--set", "time_limit_s=null", "--set", "backend=native",
           "--set", "episode.perturb.push_every_s=0.3", "--set", "episode.perturb.push_jitter_s=0.1",
           "--set", "episode.perturb.push_n=[0,8]",
           # the plain network at 0.8 leg lengths, whose first check in these short
           # episodes fails before one passes (the symmetric default's first passes)
           "--set", "controller.symmetric=false", "--set", "reference.stride_legs=0.8"]


def _checked(seconds=1.5):
    """:data:`CHECKED` with episodes of ``seconds`` (shorter: a walker sooner)."""
    return [*CHECKED, "--set", f"episode.duration_s={seconds}"]


@pytest.mark.slow
def test_the_walker_check_is_deterministic_and_resumes_bit_for_bit(tmp_path):
    """The default's stop (a walker of its K worlds that also walks a share of
    fresh worlds): the same generations, shares and chosen controller in a run
    stopped short and resumed; ``RunResult.best`` is the controller that passed
    (kill -9 and resume: test_curriculum_survives_kill_and_resume_bit_for_bit)."""
    import gaitevo
    sets = _checked(1.2)
    full = tmp_path / "full"
    r = _cli("run", "default", "--out", str(full), "--quiet", *sets)
    assert r.returncode == 0, r.stderr[-3000:]
    rows = [json.loads(x) for x in (full / "metrics.jsonl").read_text().splitlines()]
    checked = [x for x in rows if "walker_check_share" in x]
    assert checked, "no generation had a walker to check"
    assert "fresh worlds" in r.stdout and checked[-1]["walker_check_share"] >= 0.5
    # a walker that failed the check did not stop the run
    assert len(checked) >= 2 and checked[0]["walker_check_share"] < 0.5
    assert rows[-1] is checked[-1] or rows[-1] == checked[-1]
    assert gaitevo.load_run(full).best == checked[-1]["walker_check_solution"]
    # the same run stopped two generations short of its walker, then resumed
    part = tmp_path / "part"
    stop = rows[-1]["generation"]
    r = _cli("run", "default", "--out", str(part), "--quiet", *sets,
             "--set", f"generations={max(stop - 2, 1)}")
    assert r.returncode == 0, r.stderr[-3000:]
    r = _cli("resume", str(part), "--quiet", "--generations", "40")
    assert r.returncode == 0, r.stderr[-3000:]
    got = [json.loads(x) for x in (part / "metrics.jsonl").read_text().splitlines()]
    keys = ("hypervolume", "best_duration_s", "walker_check_share", "walker_check_solution",
            "physics_steps")
    assert [[x.get(k) for k in keys] for x in got] == [[x.get(k) for k in keys] for x in rows]
    with np.load(full / "front.npz") as a, np.load(part / "front.npz") as b:
        np.testing.assert_array_equal(a["X"], b["X"])
    # walker_rescore (the default): a failed check's candidates are scored by its
    # worlds; without it the search is the same up to the first check, then not
    # (two generations past the first check are enough to tell them apart)
    first = checked[0]["generation"]
    plain = tmp_path / "plain"
    r = _cli("run", "default", "--out", str(plain), "--quiet", *sets,
             "--set", "walker_rescore=false", "--set", f"generations={first + 2}")
    assert r.returncode == 0, r.stderr[-3000:]
    other = [json.loads(x) for x in (plain / "metrics.jsonl").read_text().splitlines()]
    n = min(len(other), len(rows))
    assert n > first + 1
    same = ("hypervolume", "best_duration_s", "walker_check_share", "physics_steps")
    assert [[x.get(k) for k in same] for x in other[:first + 1]] == [
        [x.get(k) for k in same] for x in rows[:first + 1]]
    # the failed check's best candidate, scored by its worlds, left the front
    assert "walker_check_solution" not in rows[first] or rows[first][
        "walker_check_solution"] != other[first].get("walker_check_solution")
    assert [x["hypervolume"] for x in other[first + 1:n]] != [
        x["hypervolume"] for x in rows[first + 1:n]]


@pytest.mark.slow
def test_the_walker_check_in_the_next_generations_batch(tmp_path):
    """``walker_in_batch``: generation g's candidate is checked in generation g+1's
    batch, in the worlds the check of its own would have drawn (the same share, a
    generation later); a passing check takes the run back to generation g, its
    checkpoint written again (every generation is checkpointed here); a run stopped
    with a check due and resumed checks what the uninterrupted one did, bit for bit."""
    import gaitevo
    sets = _checked(1.1)
    fold = ["--set", "walker_in_batch=true"]
    plain, full, part = tmp_path / "plain", tmp_path / "full", tmp_path / "part"

    def rows_of(d):
        return [json.loads(x) for x in (d / "metrics.jsonl").read_text().splitlines()]
    r = _cli("run", "default", "--out", str(full), "--quiet", *sets, *fold)
    assert r.returncode == 0, r.stderr[-3000:]
    rows = rows_of(full)
    checked = [x for x in rows if "walker_check_share" in x]
    assert len(checked) >= 2 and checked[0]["walker_check_share"] < 0.5  # a failed one
    last = rows[-1]
    assert last is checked[-1] and last["walker_check_share"] >= 0.5
    assert "fresh worlds" in r.stdout and last["walker_check_wall_s"] >= last["wall_s"]
    assert gaitevo.load_run(full).best == last["walker_check_solution"]
    ck = gaitevo.load_run(full)
    assert ck.generation == last["generation"]
    # the first check: one generation later than without walker_in_batch, the same share
    first = checked[0]["generation"] - 1
    r = _cli("run", "default", "--out", str(plain), "--quiet", *sets,
             "--set", f"generations={first}")
    assert r.returncode == 0, r.stderr[-3000:]
    other = rows_of(plain)
    assert other[-1]["walker_check_share"] == checked[0]["walker_check_share"]
    same = ("hypervolume", "best_duration_s", "physics_steps")
    assert [[x[k] for k in same] for x in other[:first]] == [
        [x[k] for k in same] for x in rows[:first]]
    # stopped with that check due (its plan made, not run), then resumed
    r = _cli("run", "default", "--out", str(part), "--quiet", *sets, *fold,
             "--set", f"generations={first}")
    assert r.returncode == 0, r.stderr[-3000:]
    r = _cli("resume", str(part), "--quiet", "--generations", "40")
    assert r.returncode == 0, r.stderr[-3000:]
    keys = ("hypervolume", "best_duration_s", "walker_check_share", "walker_check_solution",
            "physics_steps", "generation")
    assert [[x.get(k) for k in keys] for x in rows_of(part)] == [
        [x.get(k) for k in keys] for x in rows]
    with np.load(full / "front.npz") as a, np.load(part / "front.npz") as b:
        np.testing.assert_array_equal(a["X"], b["X"])


def test_the_curriculum_goes_on_to_harder_worlds_past_the_full_episode():
    """perturb_max: two growth steps past the full episode the strength is 1.5,
    episodes stay full length, nothing grows without a walker of the horizon, and
    a widened range keeps its low end positive; 1 (the default) stops at 1."""
    from gaitevo.rollout import curriculum as C
    from gaitevo.rollout import perturb as Pm

    def walk(cfg, reached=(1, 128), n=12):
        h, out = C.initial_horizon(cfg, 1000, 0.02), []
        for _ in range(n):
            out.append((int(C.episode_horizon(h, 1000)), float(C.perturb_scale(cfg, h, 1000,
                                                                               0.02))))
            h = C.next_horizon(cfg, h, reached, 1000)
        return out

    on = walk(C.CurriculumConfig(start_s=2.0, perturb_start=0.3, perturb_max=1.5))
    assert [e for e, _ in on][6:] == [1000] * 6
    assert [round(s, 4) for _, s in on][5:] == [0.8141, 1.0, 1.2, 1.5, 1.5, 1.5, 1.5]
    off = walk(C.CurriculumConfig(start_s=2.0, perturb_start=0.3))
    assert on[:7] == off[:7] and off[7:] == [(1000, 1.0)] * 5
    assert walk(C.CurriculumConfig(start_s=2.0, perturb_max=1.5), reached=(0, 128)) == \
        [(100, 1.0)] * 12
    wide = PerturbConfig(friction=(0.1, 1.9), mass=(0.9, 1.1))
    d = jax.vmap(lambda k: Pm.draw(k, wide, 3, 4, 3, 2.0, scale=2.0))(
        jax.random.split(jax.random.key(0), 256))
    f = np.asarray(d.friction)
    assert f.min() >= 0.05 and f.max() > 2.5 and np.asarray(d.mass).min() >= 0.8 - 1e-6


def test_generation_0_padded_to_the_generations_batch_is_the_same(monkeypatch):
    """With ``algorithm.reevaluate`` a generation's batch is twice generation 0's; on
    a GPU generation 0 is padded to it (lanes of one step) so that one compiled
    program runs both: its scores, front and metrics are those of the unpadded one."""
    from gaitevo.rollout.native_backend import NativeBackend
    from gaitevo.runner.config import load_config
    from gaitevo.runner.loop import initial_population
    from gaitevo.runner.run import prepare
    from gaitevo.runner.shipped import config_path
    over = [x for x in _checked() if x != "--set"] + ["algorithm.reevaluate=true"]
    cfg, _, engine = prepare(load_config(config_path("default"), over), None)
    X0 = [initial_population(cfg, engine.pb)]
    sizes, real = [], NativeBackend.episodes

    def spy(self, X, *a, **k):
        sizes.append(X.shape[0])
        return real(self, X, *a, **k)
    monkeypatch.setattr(NativeBackend, "episodes", spy)
    plain = engine.run_initial(X0)
    monkeypatch.setattr(NativeBackend, "wide_batches_are_cheap", True, raising=False)
    padded = engine.run_initial(X0)
    assert sizes == [8 * cfg.episode.trials, 2 * 8 * cfg.episode.trials]
    for a, b in zip(jax.tree_util.tree_leaves(plain), jax.tree_util.tree_leaves(padded)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert len(np.unique(np.asarray(plain[0][0].algo.F)[:, 0])) > 1  # real, varied scores


@pytest.mark.timeout(300)
def test_the_walker_check_takes_the_most_human_of_its_candidates_that_walk():
    """``walker_pick: human``: of the check's candidates that walk ``walker_share`` of
    its worlds, the one of the highest mean human-likeness there (the default,
    ``first``, the first in the front's order); the same episodes decide both, and
    both name the candidate's share and likeness. Real episodes: gaitevo 0.3's GPU
    walker's front (tests/data/gpu_0_3) in fresh worlds."""
    import dataclasses

    from gaitevo.runner.build import open_run
    from gaitevo.runner.run import make_engine
    from gaitevo.runner.walker_check import WalkerCheck

    files = open_run(ROOT / "tests" / "data" / "gpu_0_3")
    cfg = dataclasses.replace(
        files.cfg, backend="native", population=16, walker_candidates=6, walker_worlds=16,
        walker_share=0.25, walker_in_batch=False, init_from=None,
        curriculum=dataclasses.replace(files.cfg.curriculum, start_s=None))
    engine = make_engine([cfg], files.ref)
    states, _ = engine.run_initial([np.resize(files.X, (16, files.X.shape[1]))])
    first, human = (WalkerCheck(engine, dataclasses.replace(cfg, walker_pick=p))
                    for p in ("first", "human"))
    for g in range(1, 5):  # the check of generation g: its own worlds
        plan = first.plan(states, g, fixed=False)
        stats = first.run(plan)
        n, w = len(plan.cands[0]), plan.worlds
        ok = ((stats.fell == 0) & (stats.alive_steps >= engine.pb.n_steps))[: n * w]
        walked = np.minimum(ok.reshape(n, w)[:, 0::2].mean(1), ok.reshape(n, w)[:, 1::2].mean(1))
        hl = np.asarray(engine.pb.context.human_likeness(np, stats))[: n * w].reshape(n, w)
        assert np.all(np.isfinite(hl))  # a human gait to score against: every episode scored
        hl = hl.mean(1)
        passing = np.flatnonzero(walked >= cfg.walker_share)
        i, j = int(np.argmax(walked)), int(passing[np.argmax(hl[passing])])
        a, b = first.outcome(states, plan, stats), human.outcome(states, plan, stats)
        assert a.shares == [walked[i]] and a.likeness == [pytest.approx(hl[i])]
        assert b.shares == [walked[j]] and b.likeness == [pytest.approx(hl[j])]
        np.testing.assert_array_equal(a.winners[0], plan.X[0][i])
        np.testing.assert_array_equal(b.winners[0], plan.X[0][j])
        assert a.passed and b.passed and b.likeness[0] >= a.likeness[0]
        if i != j:  # the most robust candidate is not the most human one
            break
    else:
        pytest.fail(f"in no check did the picks differ: {walked}, {hl}")

"""The one generation loop: sharded over every device on every generation, the same
front on 2 devices of 2 processes as on 1 device (a sweep member in randomised worlds
equal to its solo run: tests/test_sweep.py)."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT

pytestmark = pytest.mark.timeout(900)


def _run(out, *sets, env=None):
    args = [sys.executable, "-m", "gaitevo", "run", "configs/smoke.yaml", "--out", str(out),
            "--quiet"]
    for s in sets:
        args += ["--set", s]
    r = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=850,
                       env=dict(os.environ, **(env or {})))
    assert r.returncode == 0, r.stderr[-3000:]
    with np.load(out / "front.npz") as z:
        front = (z["X"], z["F"])
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    return front, rows


#: The MJX runs of this module: 4 generations of 8 controllers, 0.3 s episodes.
SETS = ["backend=mjx", "population=8", "generations=4", "episode.duration_s=0.3",
        "checkpoint.every=2", "microbatch=3", "episode.perturb.sensor_noise=0.05"]


def _on_two_processes(argv, timeout):
    """Processes 0 and 1 of one jax.distributed run over loopback, one CPU device each
    (``argv(coordinator_address, i)``: process i's command line), both to exit 0:
    their (stdout, stderr)."""
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = dict(os.environ, **_devices(1))
    procs = [subprocess.Popen(argv(f"127.0.0.1:{port}", i), cwd=ROOT, env=env, text=True,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE) for i in (0, 1)]
    outs = [p.communicate(timeout=timeout) for p in procs]
    for p, (o, e) in zip(procs, outs):
        assert p.returncode == 0, e[-3000:]
    return outs


def _devices(n):
    flags = os.environ.get("XLA_FLAGS", "")  # conftest's (FAST_COMPILE) kept
    return {"XLA_FLAGS": f"--xla_force_host_platform_device_count={n} {flags}".strip(),
            "JAX_PLATFORMS": "cpu"}


def _front(out):
    with np.load(out / "front.npz") as z:
        X, F = z["X"], z["F"]
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    return X, F, rows


@pytest.fixture(scope="module")
def one_device(tmp_path_factory):
    """The uninterrupted MJX run on one device: its front and metrics."""
    out = tmp_path_factory.mktemp("d1") / "run"
    (X, F), rows = _run(out, *SETS, env=_devices(1))
    return X, F, rows


KEYS = ("generation", "hypervolume", "best_duration_s", "best_distance_m", "front_size")


@pytest.mark.slow
@pytest.mark.xdist_group("one_device")  # one worker computes the fixture once
def test_run_on_two_processes_equals_1_device_bit_for_bit(tmp_path, one_device):
    """`gaitevo run --coordinator ... --num-processes 2 --process-id I`, MJX backend,
    4 generations: two processes on this machine (jax.distributed over loopback), each
    with one CPU device, split every generation's episodes over the 2 devices
    (microbatch fixes the chunk each device runs; 8 controllers in chunks of 3 pad the
    batch to 9 on 1 device and to 12 on 2) and gather them; process 0 alone writes
    the run folder and reports, both exit 0, and the front and metrics equal the
    1-device run's exactly. (A two-process resume, each process reading the checkpoint,
    gave the same front bit for bit when tried by hand; resumes are bit for bit in
    tests/test_robust.py and tests/test_islands.py.)"""
    out = tmp_path / "run"
    # One device a process: on a CPU each device compiles the MJX episode for itself
    # (XLA's cache keys a CPU program by its device), so two a process cost four
    # compiles on the suite's two cores (215 s against about 60 s). Several devices of
    # one process (their shares launched in threads) are not tested here.
    args = [sys.executable, "-m", "gaitevo", "run", "configs/smoke.yaml", "--out", str(out),
            *[a for s in SETS for a in ("--set", s)], "--quiet", "--num-processes", "2"]
    outs = _on_two_processes(
        lambda address, i: args + ["--coordinator", address, "--process-id", str(i)], 850)
    assert f"{out}: generation 4" in outs[0][0] and str(out) not in outs[1][0]
    X1, F1, rows1 = one_device
    X2, F2, rows2 = _front(out)
    np.testing.assert_array_equal(X1, X2)
    np.testing.assert_array_equal(F1, F2)
    assert [[r[k] for k in KEYS] for r in rows1] == [[r[k] for k in KEYS] for r in rows2]
    assert len(rows2) == 5


AGREE = """
import sys
import jax
jax.config.update("jax_cpu_collectives_implementation", "gloo")
jax.distributed.initialize(coordinator_address=sys.argv[1], num_processes=2,
                           process_id=int(sys.argv[2]))
from gaitevo.runner.run import agreed
print("agreed", agreed(sys.argv[2] == "0"), agreed(sys.argv[2] == "1"), flush=True)
jax.distributed.shutdown()
"""


def test_a_stop_one_process_calls_for_is_every_processs():
    """Two processes (jax.distributed over loopback) whose clocks disagree on the
    time limit: each takes process 0's answer (``run.agreed``), so neither goes on
    to a generation whose collectives the other never joins."""
    outs = _on_two_processes(
        lambda address, i: [sys.executable, "-c", AGREE, address, str(i)], 300)
    for o, _ in outs:
        assert "agreed True False" in o, o


def test_best_walker_prefers_the_farther_of_equally_long_walks():
    """The progress line's best walker: longest, then farthest, even where both
    differ by less than float32 can add to 20 s (5.24 m against 6.47 m)."""
    import jax.numpy as jnp
    from gaitevo.objectives import EpisodeStats
    from gaitevo.runner.loop import _best

    def stats(dist, heading):
        n = len(dist)
        return EpisodeStats(alive_steps=jnp.full((n, 1), 1000.0), fell=jnp.zeros((n, 1)),
                            distance_m=jnp.asarray(dist, jnp.float32)[:, None],
                            lateral_m=jnp.zeros((n, 1)),
                            heading_rad=jnp.asarray(heading, jnp.float32)[:, None], sums={})

    start = jnp.full(4, -1.0, jnp.float32)
    dur = jnp.asarray([20.0, 20.0, 3.0], jnp.float32)
    b = _best(start, stats([5.24, 6.47, 9.0], [-0.15, -0.07, 0.0]), dur, 1000)
    assert b[0] == 20.0 and b[1] == pytest.approx(6.47) and b[3] == 1.0
    assert b[2] == pytest.approx(np.degrees(-0.07), abs=1e-4)
    # A later, equally long but shorter walk does not replace it; a farther one does.
    assert _best(b, stats([5.0], [0.0]), dur[:1], 1000)[1] == pytest.approx(6.47)
    assert _best(b, stats([6.6], [0.0]), dur[:1], 1000)[1] == pytest.approx(6.6)
    # A longer walk replaces it whatever its distance.
    assert _best(b, stats([1.0], [0.0]), jnp.asarray([21.0], jnp.float32), 1050)[0] == 21.0

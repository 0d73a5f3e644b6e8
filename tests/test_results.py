"""The committed CMU runs re-simulate to what their exports report (native MuJoCo, no GPU):
``results/qrio_cmu35`` (found by MJX on a GPU), ``results/qrio_cmu35_noise`` (evolved under sensor and initial-joint noise),
``results/op3_cmu35`` (the ROBOTIS OP3, default recipe), and the robust walkers
``results/builtin_robust``, ``results/default_robust`` (the built-in gait),
``results/bandai2_robust`` (Bandai-Namco's second walk), ``results/gpu_robust`` (the
built-in gait, found on MuJoCo Warp on a GPU), ``results/ankle_robust`` and
``results/ankle_rt_robust`` (the built-in gait), ``results/cmu35_robust`` (CMU 35_01),
``results/cmu0201_robust``, ``results/cmu1615_robust`` and ``results/bandai1_robust`` (three
other walks), ``results/gpu_ankle_robust`` (the built-in gait on MuJoCo Warp, an H100) and
``results/rescore_robust`` (the built-in gait, a failed walker check's candidates scored by its
worlds) and ``results/sfu_robust`` (SFU 0007, the same): the default since 2026-12-21, the
ankles' roll corrected too; ``results/twocore_robust`` (the built-in gait on two CPU cores, a
32-world walker check); ``results/twocore_apart_robust`` (the built-in gait on two CPU cores,
the default since 2026-12-22: a walker check in the robustness table's sorts of world, the
best parents scored again); ``results/gpu_apart_robust`` (the same recipe at population 512 on
MuJoCo Warp, one H100); ``results/twocore_share85_robust`` (the built-in gait on two CPU cores,
the default since the evening of 2026-12-22: the check's share 85 %) and
``results/gpu_batch_robust`` (the same on one H100, the check in the next generation's batch);
``results/gpu_op3_robust`` (the ROBOTIS OP3 on the built-in gait, one H200: pushes of the
table's 10 N in evolution, eight worlds a generation); ``results/gpu_op3_cmu35_robust`` (the
OP3 on CMU 35_01, one H100: evolved in the table's own worlds, sixteen a generation scored by
their mean, from a CPU run's walkers, ``init_from``)."""

import json
from pathlib import Path

import pytest

from gaitevo.analysis.evaluate import evaluate

RESULTS = Path(__file__).resolve().parents[1] / "results"


@pytest.mark.timeout(300)
def test_committed_walker_walks_the_whole_episode():
    run = RESULTS / "qrio_cmu35"
    rows = json.loads((run / "export" / "front.json").read_text())["solutions"]
    res = evaluate(run, 0, native=True)
    assert res["episode_s"] == pytest.approx(20.0)
    assert not res["fell"] and res["duration_s"] == pytest.approx(20.0)
    assert res["distance_m"] >= 0.7 * res["reference_distance_m"]
    assert res["distance_m"] == pytest.approx(rows[0]["distance_m"], abs=1e-6)
    assert res["mean_correction_rad"] == pytest.approx(rows[0]["mean_correction_rad"], abs=1e-9)
    assert res["heading_deg"] == pytest.approx(rows[0]["heading_deg"], abs=1e-6)
    # The untouched reference (the front's zero-correction end) falls early.
    least = min(rows, key=lambda r: r["mean_correction_rad"])
    assert least["mean_correction_rad"] == 0.0 and least["fell"] and least["duration_s"] < 2.0


@pytest.mark.timeout(300)
def test_noise_trained_walker_walks_without_noise_and_mostly_with_it():
    run = RESULTS / "qrio_cmu35_noise"
    res = evaluate(run, 0, native=True, perturb={})  # every perturbation off
    assert not res["fell"] and res["duration_s"] == pytest.approx(20.0)
    assert res["distance_m"] >= 0.7 * res["reference_distance_m"]
    noisy = evaluate(run, 0, native=True, perturb={"sensor_noise": 0.05}, trials=20)
    assert noisy["walk_share"] == pytest.approx(0.85)  # docs/RESULTS.md


@pytest.mark.timeout(300)
def test_committed_op3_walker_walks_the_whole_episode():
    """``results/op3_cmu35``: the ROBOTIS OP3 (../shared/robots) on CMU 35_01 with the
    default recipe, found natively at generation 10 (docs/RESULTS.md)."""
    run = RESULTS / "op3_cmu35"
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    res = evaluate(run, 0, native=True)
    assert res["episode_s"] == pytest.approx(20.0)
    assert not res["fell"] and res["duration_s"] == pytest.approx(20.0)
    assert res["distance_m"] >= 0.7 * res["reference_distance_m"]
    assert res["distance_m"] == pytest.approx(rows[-1]["best_distance_m"], abs=1e-4)
    assert res["heading_deg"] == pytest.approx(rows[-1]["best_heading_deg"], abs=0.01)


@pytest.mark.timeout(300)
@pytest.mark.parametrize("name", ["builtin_robust", "default_robust", "bandai2_robust",
                                  "gpu_robust", "ankle_robust", "ankle_rt_robust",
                                  "cmu35_robust", "cmu0201_robust", "cmu1615_robust",
                                  "bandai1_robust", "gpu_ankle_robust", "rescore_robust",
                                  "sfu_robust", "twocore_robust", "twocore_apart_robust",
                                  "gpu_apart_robust", "twocore_share85_robust",
                                  "gpu_batch_robust", "gpu_op3_robust",
                                  "gpu_op3_cmu35_robust"])
def test_committed_robust_walker_takes_its_pushes(name):
    """Each committed robust walker (the module docstring says what each is;
    docs/RESULTS.md, "Committed runs", how it was found) walks the nominal 20 s, and its
    committed robustness table re-simulates (the 10 N pushes, 50 worlds): the same
    worlds walked and the same falls (``_close``)."""
    from gaitevo.analysis.robustness import KINDS, robustness
    run = RESULTS / name
    table = json.loads((run / "robustness.json").read_text())
    res = evaluate(run, table["solution"], native=True, perturb={})  # nominal world
    assert not res["fell"] and res["duration_s"] == pytest.approx(20.0)
    assert res["distance_m"] >= 0.7 * res["reference_distance_m"]
    push = robustness(run, table["solution"], table["trials"],
                      kinds={"push 10 N": KINDS["push 10 N"]})["kinds"]["push 10 N"]
    assert _close(push, table["kinds"]["push 10 N"])
    assert push["walk_share"] >= 0.8


def _close(a, b, key: str = "") -> bool:
    """``a`` equals ``b`` in every key, list length, string and integer, and to within
    ``TOL`` in every float (the worlds' means of distance and heading, the falls' times
    and push directions: a processor without AVX-512 computes the pushes' float32 draws
    in other last bits, and a walk of 20 s carries them on)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(
            _close(a[k], b[k], k) for k in a)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(
            _close(x, y, key) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return abs(a - b) <= TOL.get(key, 1e-3)
    return a == b


#: Float tolerances by key (default 1e-3: seconds, metres, shares).
TOL = {"heading_deg": 1.0, "push_deg": 0.01}

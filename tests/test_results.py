"""The committed flagship runs (``results/``, docs/RESULTS.md says what each is) re-simulate
to what their exports report, natively, with no GPU: each walker walks its own world as
``export/front.json`` and ``similarity.json`` say, and a sample of its committed robustness
table (one of the 50 worlds, in three of the kinds of perturbation, other kinds for each
flagship) comes out the same."""

import functools
import json
from pathlib import Path

import pytest

from gaitevo.analysis.evaluate import evaluate

RESULTS = Path(__file__).resolve().parents[1] / "results"
#: a flagship: a run folder (``results/NAME``) or a sweep's (``results/SWEEP``, its
#: summary.csv beside its members' run folders, ``SWEEP/MEMBER``)
SWEEPS = sorted(p.name for p in RESULTS.iterdir() if (p / "summary.csv").is_file())
FLAGSHIPS = sorted([p.name for p in RESULTS.iterdir() if (p / "export").is_dir()] +
                   [f"{s}/{m.name}" for s in SWEEPS for m in (RESULTS / s).iterdir()
                    if (m / "export").is_dir()])


def test_results_hold_the_flagships_exported_and_no_more():
    """At most eight flagship folders (runs, or a sweep of runs), each run exported (report,
    video, the standalone controller, robustness and similarity), no absolute paths in its
    config, tables and report, 24 MB in all."""
    folders = sorted(p.name for p in RESULTS.iterdir() if p.is_dir())
    assert 6 <= len(folders) <= 8 and folders == sorted({f.split("/")[0] for f in FLAGSHIPS})
    for s in SWEEPS:  # a sweep's summary lists its members, each exported
        import csv
        rows = list(csv.DictReader(open(RESULTS / s / "summary.csv")))
        assert sorted(f"{s}/{r['run']}" for r in rows) == [f for f in FLAGSHIPS
                                                          if f.startswith(f"{s}/")]
        assert (RESULTS / s / "report.html").is_file()
    size = sum(f.stat().st_size for f in RESULTS.rglob("*") if f.is_file())
    assert size <= 24 * 2**20, size
    for name in FLAGSHIPS:
        ex = RESULTS / name / "export"
        for f in ("report.html", "front.csv", "controller.json", "robot.mjb",
                  "play_controller.py", "robustness.json", "similarity.json"):
            assert (ex / f).is_file(), (name, f)
        assert list(ex.glob("video_*.mp4")), name
        for f in [RESULTS / name / "config.yaml", *ex.glob("*.json"), ex / "report.html"]:
            text = f.read_text()  # no path of the machine that made it
            assert not any(p in text for p in ("/work/", "/home/", "/tmp/", "/root/")), f


@pytest.mark.timeout(300)
@pytest.mark.parametrize("name", FLAGSHIPS)
def test_flagship_walker_walks_its_own_world_as_exported(name):
    run = RESULTS / name
    sim = json.loads((run / "export" / "similarity.json").read_text())
    res = evaluate(run, sim["solution"], native=True)
    assert not res["fell"] and res["duration_s"] == pytest.approx(20.0)
    assert res["distance_m"] >= 0.7 * res["reference_distance_m"]
    assert res["distance_m"] == pytest.approx(sim["distance_m"], abs=1e-6)
    assert res["human_likeness"] == pytest.approx(sim["human_likeness"], abs=1e-6)


SAMPLE = [37]  # one world of each kind's 50: a fiftieth of the cost
PER_RUN = 3     # kinds a flagship re-simulates, a different three for each (every kind
#                 is re-simulated in four or more flagships; all 112: 67 s of the suite)


@functools.cache
def _kinds(name: str) -> list[str]:
    """The kinds of its table that flagship ``name`` re-simulates: ``PER_RUN`` of them,
    taken in turn along the flagships so that every kind is in several."""
    kinds = list(json.loads((RESULTS / name / "export" / "robustness.json").read_text())
                 ["kinds"])
    i = FLAGSHIPS.index(name)
    return [kinds[(PER_RUN * i + j) % len(kinds)] for j in range(PER_RUN)]


RESIMULATE = """
import json, sys
from gaitevo.analysis.robustness import robustness
out = {}
for arg in sys.argv[1:]:
    name, *kinds = arg.split("|")
    t = json.load(open(f"results/{name}/export/robustness.json"))
    out[name] = robustness(f"results/{name}", t["solution"], t["trials"], worlds=%r,
                           kinds={k: t["kinds"][k]["perturb"] for k in kinds})["kinds"]
print(json.dumps(out))
""" % SAMPLE


@pytest.fixture(scope="module")
def again():
    """Every flagship's robustness table in a sample of its worlds and kinds (each world
    the same as in the whole table), computed anew in one process of the XLA settings a
    user's run has: the suite's fast-compile flags (conftest.py) draw the worlds'
    random perturbations in other last bits, and a walk of 20 s carries them on."""
    import os
    import subprocess
    import sys
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    args = ["|".join([name, *_kinds(name)]) for name in FLAGSHIPS]
    r = subprocess.run([sys.executable, "-c", RESIMULATE, *args], cwd=RESULTS.parent,
                       capture_output=True, text=True, timeout=900, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_the_sample_covers_every_kind_and_some_falls():
    """The re-simulated sample: every kind of the tables in at least four flagships, and
    falls among the sampled worlds to compare (not only walks that last the 20 s)."""
    seen, falls, every = {}, 0, set()
    for name in FLAGSHIPS:
        table = json.loads((RESULTS / name / "export" / "robustness.json").read_text())
        every |= set(table["kinds"])
        for kind in _kinds(name):
            seen[kind] = seen.get(kind, 0) + 1
            falls += sum(f["world"] in SAMPLE for f in table["kinds"][kind]["falls"])
    assert set(seen) == every and min(seen.values()) >= 4 and falls >= 4, (seen, falls)


@pytest.mark.slow
@pytest.mark.xdist_group("robustness_tables")  # one worker computes the tables once
@pytest.mark.timeout(1000)
@pytest.mark.parametrize("name", FLAGSHIPS)
def test_flagship_robustness_table_re_simulates_row_by_row(name, again):
    """The sampled kinds of the committed table (:func:`_kinds`), in a sample of its
    worlds: the same worlds walked and the same falls (``_close``)."""
    table = json.loads((RESULTS / name / "export" / "robustness.json").read_text())
    kinds = _kinds(name)
    assert list(again[name]) == kinds
    for kind in kinds:
        row = table["kinds"][kind]
        falls = [f for f in row["falls"] if f["world"] in SAMPLE]
        assert _close(again[name][kind]["falls"], falls), (name, kind)


def _close(a, b, key: str = "") -> bool:
    """``a`` equals ``b`` in every key of ``b``, list length, string and integer, and to within
    ``TOL`` in every float (the worlds' means of distance and heading, the falls' times
    and push directions: the float32 draws of another processor or kernel set differ in
    the last bits, which a walk of 20 s carries on; conftest.py fixes numpy's)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and b.keys() <= a.keys() and all(
            _close(a[k], b[k], k) for k in b)  # a table of gaitevo 0.3 has fewer keys
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(
            _close(x, y, key) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return abs(a - b) <= TOL.get(key, 1e-3)
    return a == b


#: Float tolerances by key (default 1e-3: seconds, metres, shares).
TOL = {"heading_deg": 1.0, "push_deg": 0.01}

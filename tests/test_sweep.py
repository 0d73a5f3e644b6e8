"""Sweeps: grid x zip, shared batched programs, resume, summary."""

import csv
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT

pytestmark = pytest.mark.timeout(900)


@pytest.mark.slow
def test_sweep_groups_resume_and_summary(tmp_path):
    sweep = tmp_path / "s.yaml"
    sweep.write_text(f"""
base: {ROOT / 'configs' / 'smoke.yaml'}
set: {{generations: 4, episode.duration_s: 1.0, backend: native, checkpoint.every: 2}}
grid:
  population: [8, 12]
zip:
  seed: [0, 1]
""")
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "gaitevo", "sweep", str(sweep), "--out", str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.count("group of 2 run(s)") == 2  # population splits shapes; seeds share
    rows = list(csv.DictReader(open(out / "summary.csv")))
    assert len(rows) == 4 and {int(x["group_size"]) for x in rows} == {2}
    assert all(int(x["generations"]) == 4 for x in rows)
    # every generation run and no walker (1 s episodes of a 4-generation search), not exported
    assert {x["status"] for x in rows} == {"finished"}
    assert {x["walker_s"] for x in rows} == {"nan"} and {x["robust"] for x in rows} == {""}
    # A member of a shared program gives what a run of its own gives.
    member = out / "population=8,seed=1"
    solo = tmp_path / "solo"
    r2 = subprocess.run([sys.executable, "-m", "gaitevo", "run", "configs/smoke.yaml", "--out",
                         str(solo), "--quiet", "--set", "generations=4", "--set",
                         "episode.duration_s=1.0", "--set", "backend=native", "--set",
                         "population=8", "--set", "seed=1", "--set", "checkpoint.every=2"],
                        cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r2.returncode == 0, r2.stderr[-2000:]
    with np.load(member / "front.npz") as a, np.load(solo / "front.npz") as b:
        np.testing.assert_array_equal(a["F"], b["F"])
        np.testing.assert_array_equal(a["X"], b["X"])
    # Run again: finished runs are skipped, the summary is the same.
    before = (member / "front.npz").read_bytes()
    r3 = subprocess.run([sys.executable, "-m", "gaitevo", "sweep", str(sweep), "--out", str(out)],
                        cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r3.returncode == 0
    assert (member / "front.npz").read_bytes() == before
    assert list(csv.DictReader(open(out / "summary.csv"))) == rows


def test_a_sweep_row_reads_the_members_walker_and_export(tmp_path):
    """A member that found a walker and was exported (a committed run, as a sweep's
    member folder): its row says when the check passed and the exported walker's
    robustness and own-world walk, and the sweep's page shows them."""
    import json
    import shutil

    from gaitevo.analysis.runs import run_row
    from gaitevo.analysis.sweep import member_row, write_report
    d = tmp_path / "seed=1"
    shutil.copytree(ROOT / "results" / "qrio_default", d)
    run = run_row(d)
    row = member_row("seed=1", 1, d, run)
    last = json.loads((d / "metrics.jsonl").read_text().splitlines()[-1])
    rob = json.loads((d / "export" / "robustness.json").read_text())
    sim = json.loads((d / "export" / "similarity.json").read_text())
    assert row["status"] == "walker" and row["walker_s"] == last["wall_s"]
    assert row["robust"] == "yes"
    assert row["all_at_once"] == rob["kinds"]["all at once"]["walk_share"]
    assert row["own_distance_m"] == sim["distance_m"] != row["best_distance_m"]
    page = write_report(tmp_path, "s", [row], [run]).read_text()
    assert "walker_s" in page and "seed=1/export/report.html" in page


@pytest.mark.slow
def test_a_sweep_exports_its_members_as_a_run_would(tmp_path):
    sweep = tmp_path / "s.yaml"
    sweep.write_text(f"""
base: {ROOT / 'configs' / 'smoke.yaml'}
set: {{generations: 2, episode.duration_s: 1.0, backend: native, export: true}}
zip:
  seed: [0]
""")
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "gaitevo", "sweep", str(sweep), "--out", str(out)],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    assert (out / "seed=0" / "export" / "report.html").is_file()
    (row,) = list(csv.DictReader(open(out / "summary.csv")))
    assert row["robust"] in ("yes", "no") and 0 <= float(row["all_at_once"]) <= 1
    assert "seed=0/export/report.html" in (out / "report.html").read_text()

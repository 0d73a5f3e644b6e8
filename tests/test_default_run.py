"""The README's main job: configs/default.yaml finds a walker (without the export,
which tests/test_runner.py covers)."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT


@pytest.mark.timeout(900)
def test_default_config_finds_a_walker(tmp_path):
    out = tmp_path / "default"
    r = subprocess.run([sys.executable, "-m", "gaitevo", "run", "configs/default.yaml", "--out",
                        str(out), "--set", "export=false", "--set", "time_limit_s=780"],
                       cwd=ROOT, capture_output=True, text=True, timeout=880)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "HV" in r.stderr and "steps/s" in r.stderr  # the progress bar
    assert "a walker of the whole episode at generation" in r.stdout, r.stdout[-2000:]
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    # The curriculum starts at 2 s and grows to the whole episode.
    assert rows[0]["horizon_s"] == pytest.approx(2.0) and rows[-1]["horizon_s"] == 20.0
    # Generation 0 holds the no-correction controller: the reference alone falls.
    assert rows[0]["best_duration_s"] < 3.0
    last = rows[-1]
    assert last["best_duration_s"] == pytest.approx(20.0) and last["best_walk_share"] == 1.0
    # stop_at_walker stops at the walker's own generation, not at a later checkpoint.
    assert rows[-2]["best_duration_s"] < 20.0
    # A walker travels: the distance guard holds it to at least 75 % of the
    # reference's pace less 0.2 m (4.37 m of the built-in gait's 6.09 m).
    assert last["best_distance_m"] > 4.3
    with np.load(out / "front.npz") as z:
        F = z["F"]
    assert np.all(np.isfinite(F)) and len(F) >= 2

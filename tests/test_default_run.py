"""The README's main job, as CI can afford it: configs/default.yaml under a time limit."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT


@pytest.mark.timeout(600)
def test_default_config_runs_its_curriculum(tmp_path):
    out = tmp_path / "default"
    r = subprocess.run([sys.executable, "-m", "gaitevo", "run", "configs/default.yaml", "--out",
                        str(out), "--set", "time_limit_s=60", "--set", "export=false"],
                       cwd=ROOT, capture_output=True, text=True, timeout=580)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "HV" in r.stderr and "steps/s" in r.stderr  # the progress bar
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert len(rows) >= 20 and rows[0]["horizon_s"] == pytest.approx(2.0)
    # Evolution improves on the reference replay (generation 0 holds the
    # no-correction controller), and the curriculum lengthens the episodes.
    assert rows[-1]["best_duration_s"] > rows[0]["best_duration_s"]
    assert rows[-1]["horizon_s"] > rows[0]["horizon_s"]
    assert rows[-1]["best_distance_m"] > 0.2  # it walks forward, not in place
    with np.load(out / "front.npz") as z:
        F = z["F"]
    assert np.all(np.isfinite(F)) and len(F) >= 2

"""The README's main job: the default config end to end, as CI runs it."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT


@pytest.mark.timeout(600)
def test_default_config_end_to_end(tmp_path):
    out = tmp_path / "default"
    r = subprocess.run([sys.executable, "-m", "gaitevo", "run", "configs/default.yaml", "--out",
                        str(out)], cwd=ROOT, capture_output=True, text=True, timeout=580)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "generation 30" in r.stdout
    assert "HV" in r.stderr and "steps/s" in r.stderr  # the progress bar
    rows = [json.loads(l) for l in (out / "metrics.jsonl").read_text().splitlines()]
    assert len(rows) == 31
    # Evolution improves on the reference replay (generation 0 holds the
    # no-correction controller): a longer walk and a larger hypervolume.
    assert rows[-1]["best_duration_s"] > rows[0]["best_duration_s"]
    assert rows[-1]["hypervolume"] > rows[0]["hypervolume"]
    with np.load(out / "front.npz") as z:
        F = z["F"]
    assert np.all(np.isfinite(F)) and len(F) >= 2

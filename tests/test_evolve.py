"""The main job end to end on the built-in default (native backend, small)."""

import csv

import numpy as np
import pytest

from gaitevo.cli import main


@pytest.mark.timeout(300)
def test_evolve_default_end_to_end(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["evolve", "--pop", "16", "--generations", "4", "--duration", "2", "--backend",
            "native", "--out", str(out)]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert text.count("gen ") == 4 and "HV" in text and "steps/s" in text
    rows = list(csv.DictReader(open(out / "front.csv")))
    assert rows and all(0 <= float(r["duration_fraction"]) <= 1 for r in rows)
    hv = [float(l.split('"hypervolume": ')[1].split(",")[0])
          for l in (out / "metrics.jsonl").read_text().splitlines()]
    assert all(b >= a - 1e-12 for a, b in zip(hv, hv[1:]))  # elitist: never worse
    # Same seed, same result.
    out2 = tmp_path / "run2"
    assert main(args[:-1] + [str(out2)]) == 0
    np.testing.assert_array_equal(np.load(out / "front.npz")["F"], np.load(out2 / "front.npz")["F"])

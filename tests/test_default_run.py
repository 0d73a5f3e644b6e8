"""The README's main job, shortened: ``gaitevo run default`` for three generations
shows its progress, starts its curriculum at 2 s and exports the front with a video.
Finding the 20 s walker takes minutes: scripts/check_main_job.py checks that."""

import json
import subprocess
import sys

import pytest
from conftest import ROOT


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_default_run_starts_its_curriculum_and_exports(tmp_path):
    out = tmp_path / "default"
    r = subprocess.run([sys.executable, "-m", "gaitevo", "run", "default", "--out", str(out),
                        "--set", "generations=3"], cwd=ROOT, capture_output=True, text=True,
                       timeout=580)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "HV" in r.stderr and "steps/s" in r.stderr  # the progress bar
    assert "human-likeness" in r.stderr
    rows = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert [row["generation"] for row in rows] == [0, 1, 2, 3]
    # The curriculum starts at 2 s; generation 0 holds the no-correction
    # controller, and the reference alone falls.
    assert rows[0]["horizon_s"] == pytest.approx(2.0) and rows[0]["best_duration_s"] < 3.0
    ex = out / "export"
    assert (ex / "front.png").stat().st_size > 0 and (ex / "front.csv").exists()
    from gaitevo.viz.video import _loads
    if _loads("EGL") or _loads("OSMesa"):  # OpenGL here: the video is owed
        assert any(ex.glob("video_*.mp4")), r.stderr[-2000:]
    else:
        assert "no video" in r.stderr
    assert f"wrote {ex}" in r.stdout

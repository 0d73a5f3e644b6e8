"""The run report and the viewer, checked where people look at them.

``report.html`` is loaded from the file system by headless Chromium (the
system package); the test reads the DOM *after* the browser rendered it (the
page's script marks each section it laid out, counts the front's points and
the progress curves, and records the embedded video's duration once the
browser has decoded its metadata) and takes a screenshot. ``gaitevo view``
runs under Xvfb and a screenshot of the X display must show the robot drawn.
"""

import re
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
XVFB = shutil.which("xvfb-run")


def _chromium(*args, timeout=120):
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                           "--hide-scrollbars", "--virtual-time-budget=10000", *args],
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium (apt-get install chromium)")
@pytest.mark.timeout(600)
def test_report_renders_in_a_browser(tmp_path):
    import gaitevo
    from gaitevo.analysis.export import export
    run = tmp_path / "run"
    gaitevo.run({"population": 8, "generations": 2, "episode": {"duration_s": 2.0},
                 "reference": {"duration_s": 3.0}, "curriculum": {"start_s": None},
                 "backend": "native", "export": False, "time_limit_s": None,
                 "stop_at_walker": False}, out=run, progress=False)
    out = export(run, robustness_trials=4, log=lambda *a: None)
    page = out / "report.html"
    assert page.stat().st_size > 10_000
    for attempt in range(4):  # a loaded machine may dump the page before the video decoded
        r = _chromium("--dump-dom", page.as_uri())
        assert r.returncode == 0, r.stderr[-2000:]
        dom = r.stdout
        body = re.search(r"<body[^>]*>", dom).group(0)
        if "data-video-s=" in body or "data-video-error" in body:
            break
        time.sleep(2)
    assert 'data-loaded="yes"' in body
    sections = dict(re.findall(r'<section id="([^"]+)" data-rendered="(\w+)"', dom))
    for s in ("summary", "front", "video", "robustness", "progress", "config", "reproduce"):
        assert sections.get(s) == "yes", (s, sections)
    assert any(k.startswith("img-joints") for k in sections)
    n_front = len(np.load(out / "front.npz")["solution"])
    assert int(re.search(r'data-points="(\d+)"', body).group(1)) == n_front + 1  # + the best
    assert int(re.search(r'data-curves="(\d+)"', body).group(1)) == 4  # + human-likeness
    # the browser decoded the embedded video: its length is the walker's simulated time
    video_s = float(re.search(r'data-video-s="([\d.]+)"', body).group(1))
    assert 0.1 < video_s <= 2.1 and 'data-video-error' not in body
    assert re.search(r'data-video-size="\d+x\d+"', body)
    shot = tmp_path / "report.png"
    r = _chromium("--window-size=1100,1600", f"--screenshot={shot}", page.as_uri())
    assert shot.exists() and shot.stat().st_size > 20_000
    from PIL import Image
    im = np.asarray(Image.open(shot).convert("RGB"))
    assert len(np.unique(im.reshape(-1, 3), axis=0)) > 200  # text, plot, video frame


@pytest.mark.skipif(XVFB is None, reason="no xvfb-run (apt-get install xvfb)")
@pytest.mark.timeout(300)
def test_view_draws_the_walker_under_xvfb(tmp_path):
    pytest.importorskip("mss")
    from conftest import ROOT
    script = tmp_path / "shot.py"
    script.write_text(f"""
import subprocess, sys, time
import mss, mss.tools
p = subprocess.Popen([sys.executable, "-m", "gaitevo", "view",
                      {str(ROOT / 'results' / 'qrio_default')!r}, "--seconds", "12"],
                     stdout=subprocess.PIPE, text=True)
line = p.stdout.readline()
time.sleep(3)
with mss.MSS() as s:
    for i in range(4):  # the walker moves under a loaded machine's clock: four looks
        img = s.grab(s.monitors[1])
        mss.tools.to_png(img.rgb, img.size, output={str(tmp_path)!r} + f"/view{{i}}.png")
        time.sleep(1.5)
out = p.stdout.read()
print(line.strip()); print(out.strip()); print("rc", p.wait())
""")
    r = subprocess.run([XVFB, "-a", "-s", "-screen 0 1280x800x24", sys.executable, str(script)],
                       capture_output=True, text=True, timeout=240, cwd=ROOT)
    assert "rc 0" in r.stdout, r.stdout + r.stderr[-2000:]
    assert "walks 20.00 s in the robot's own world" in r.stdout
    from PIL import Image
    seen = []
    for i in range(4):
        im = np.asarray(Image.open(tmp_path / f"view{i}.png").convert("RGB")).astype(int)
        scene = im[110:530, 270:580]  # the 3D view, right of the viewer's left panel
        # the floor is a blue-grey checker and the sky black; the robot is neutral grey
        robot = (np.abs(scene[..., 0] - scene[..., 2]) < 6) & (scene.mean(-1) > 60)
        seen.append((scene.std(), robot.mean()))
    # the walker fills 2.2-4 % of the crop (2.2-2.6 % on a loaded 2-core machine), a
    # scene without it none: the floor's checker is bluish, the sky black
    assert max(sd for sd, _ in seen) > 15 and max(r for _, r in seen) > 0.01, seen

def test_view_without_a_display_says_so(monkeypatch):
    from conftest import ROOT
    env = {k: v for k, v in __import__("os").environ.items()
           if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run([sys.executable, "-m", "gaitevo", "view",
                        str(ROOT / "results" / "qrio_default")], capture_output=True,
                       text=True, env=env, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "needs a display" in r.stderr

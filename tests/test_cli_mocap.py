"""mocap import / show / fetch and replay, end to end."""

import functools
import http.server
import shutil
import threading

import numpy as np
import pytest
from conftest import AMC, ASF, BVH

from gaitevo.cli import main
from gaitevo.reference import load_reference


def test_import_show(tmp_path, capsys):
    out = tmp_path / "35.npz"
    assert main(["mocap", "import", str(ASF), str(AMC), "--robot", "qrio", "-o", str(out),
                 "--duration", "6", "--amplitude", "1", "--no-symmetric"]) == 0
    text = capsys.readouterr().out
    # Level soles ask the swing ankle for more than its +-1 rad in deep knee flexion: reported.
    assert "stride 1.1" in text and "clipped: l_ankle_pitch" in text
    assert "walk: 0.26-2.77 s of the capture" in text
    ref = load_reference(out)
    assert ref.arrays.q.shape == (300, 22)
    png = tmp_path / "curves.png"
    assert main(["mocap", "show", str(out), "-o", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20000


def test_import_bvh(tmp_path):
    out = tmp_path / "02.npz"
    assert main(["mocap", "import", str(BVH), "-o", str(out), "--duration", "4"]) == 0
    assert load_reference(out).meta["source"] == ["02_01.bvh"]


@pytest.fixture
def cmu_server(tmp_path):
    root = tmp_path / "site"
    (root / "subjects" / "35").mkdir(parents=True)
    shutil.copy(ASF, root / "subjects" / "35" / "35.asf")
    shutil.copy(AMC, root / "subjects" / "35" / "35_01.amc")
    (root / "subjects" / "35" / "35_02.amc").write_text("1\nroot 0 0 0\n")  # broken trial
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(root))
    handler.log_message = lambda *a: None
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    th = threading.Thread(target=srv.serve_forever, daemon=True)
    th.start()
    yield f"http://127.0.0.1:{srv.server_address[1]}", root
    srv.shutdown()


def test_fetch_from_loopback(tmp_path, cmu_server, capsys):
    url, root = cmu_server
    dest = tmp_path / "cache"
    assert main(["mocap", "fetch", "35_01", "--dest", str(dest), "--base-url", url]) == 0
    assert (dest / "35.asf").read_bytes() == ASF.read_bytes()
    assert (dest / "35_01.amc").read_bytes() == AMC.read_bytes()
    # Cached: a second fetch works with the server's copy gone.
    (root / "subjects" / "35" / "35_01.amc").unlink()
    assert main(["mocap", "fetch", "35_01", "--dest", str(dest), "--base-url", url]) == 0
    capsys.readouterr()
    # A missing trial and a corrupt one: one line each, nothing left in the cache.
    assert main(["mocap", "fetch", "35_09", "--dest", str(dest), "--base-url", url]) == 2
    assert "35_09.amc" in capsys.readouterr().err
    assert main(["mocap", "fetch", "35_02", "--dest", str(dest), "--base-url", url]) == 2
    assert "35_02.amc:" in capsys.readouterr().err
    assert not (dest / "35_02.amc").exists() and not (dest / "35_09.amc").exists()


@pytest.mark.timeout(300)
def test_replay_falls_and_renders(tmp_path, capsys):
    out = tmp_path / "35.npz"
    assert main(["mocap", "import", str(ASF), str(AMC), "-o", str(out), "--duration", "5"]) == 0
    video = tmp_path / "replay.mp4"
    assert main(["replay", str(out), "--video", str(video), "--json"]) == 0
    text = capsys.readouterr().out
    assert "open-loop replay fell at" in text
    import json
    res = json.loads(text.strip().splitlines()[-1])
    assert res["fell"] and 0.1 < res["fall_time_s"] < 5
    assert video.stat().st_size > 5000
    import imageio.v2 as imageio
    frames = imageio.mimread(video)
    assert len(frames) > 10 and np.asarray(frames[0]).std() > 5  # a picture, not blank

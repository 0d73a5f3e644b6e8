"""The walk detector knows walking: alternating feet, a human rhythm, a plausible frame time.

Real captures in, each refusal one line that says what was found: CMU 02_01
made to hop (its right leg given the left leg's angles, so both feet leave and
land together), and CMU 02_01 with its frame time mislabelled (a 120 Hz take
said to be 25 Hz), refused with the frame time that fits and accepted with it.
"""

import re
import subprocess
import sys

import pytest
from conftest import SHARED

BVH = SHARED / "mocap" / "cmu" / "02_01.bvh"
LEG = ("UpLeg", "Leg", "Foot", "ToeBase")


def _columns(lines):
    """joint -> (first column, channel names) of a BVH hierarchy."""
    out, col, joint = {}, 0, None
    for ln in lines:
        w = ln.split()
        if w and w[0] in ("ROOT", "JOINT"):
            joint = w[1]
        elif w and w[0] == "CHANNELS":
            out[joint] = (col, w[2:])
            col += int(w[1])
        elif w and w[0] == "MOTION":
            break
    return out


def hopping_copy(path):
    """02_01 with the right leg's channels set to the left leg's, mirrored
    (Y and Z rotations negated): both legs swing and land together."""
    lines = BVH.read_text().splitlines()
    cols = _columns(lines)
    start = next(i for i, ln in enumerate(lines) if ln.startswith("Frame Time")) + 1
    for i in range(start, len(lines)):
        v = lines[i].split()
        for part in LEG:
            (lc, names), (rc, _) = cols["Left" + part], cols["Right" + part]
            for k, name in enumerate(names):
                x = float(v[lc + k])
                v[rc + k] = repr(-x if name[0] in "YZ" else x)
        lines[i] = " ".join(v)
    path.write_text("\n".join(lines) + "\n")
    return path


def test_shared_walks_take_turns():
    from gaitevo.mocap.data import resolve_files
    from gaitevo.reference.build import walk_stretch
    for name in ("cmu:35_01", "cmu:02_01", "data:more/0007_Walking001.bvh",
                 "data:more/dataset-1_walk_normal_001.bvh"):
        _, _, walk = walk_stretch([str(p) for p in resolve_files([name])])
        assert walk["walk_feet_together"] < 0.2, name
        assert min(walk["walk_landings"]) >= 1, name


def _run(*args):
    return subprocess.run([sys.executable, "-m", "gaitevo", *args], capture_output=True,
                          text=True, timeout=300)


def test_a_hop_is_refused(tmp_path):
    hop = hopping_copy(tmp_path / "hop.bvh")
    r = _run("run", "default", "--out", str(tmp_path / "run"), "--set",
             f"reference.files=[{hop}]", "--set", "generations=1")
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr[-2000:]
    assert len(r.stderr.strip().splitlines()) == 1
    assert "both feet move together" in r.stderr and "hopping or jumping" in r.stderr
    assert str(hop) in r.stderr
    assert not (tmp_path / "run").exists()


def test_a_wrong_frame_time_is_named_and_can_be_overridden(tmp_path):
    text = BVH.read_text()
    bad = tmp_path / "25hz.bvh"
    bad.write_text(re.sub(r"Frame Time:\s*\S+", "Frame Time: 0.04", text, count=1))
    r = _run("run", "default", "--out", str(tmp_path / "run"), "--set",
             f"reference.files=[{bad}]", "--set", "generations=1")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    msg = r.stderr.strip()
    assert len(msg.splitlines()) == 1 and "frame time is likely wrong" in msg
    assert "reference.frame_time_s" in msg
    suggested = float(re.search(r"about ([\d.]+) s would make", msg).group(1))
    assert suggested == pytest.approx(1 / 120, rel=0.25)  # the take's real rate
    from gaitevo.reference.build import walk_stretch
    from gaitevo.reference.options import ReferenceOptions
    kin, _, walk = walk_stretch([str(bad)], ReferenceOptions(frame_time_s=1 / 120))
    assert kin.frame_rate_hz == pytest.approx(120) and walk["walk_feet_together"] < 0.2

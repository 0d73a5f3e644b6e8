"""Malformed mocap files: one line naming file and line, exit 2, nothing written."""

import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import AMC, ASF, BVH
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gaitevo.cli import main
from gaitevo.errors import InputFormatError
from gaitevo.mocap import read_amc, read_asf, read_bvh

AMC_LINES = AMC.read_text().splitlines()
BVH_LINES = BVH.read_text().splitlines()


def _write(tmp_path, name, lines_or_bytes):
    p = tmp_path / name
    if isinstance(lines_or_bytes, bytes):
        p.write_bytes(lines_or_bytes)
    else:
        p.write_text("\n".join(lines_or_bytes) + "\n")
    return p


def _frame_start(k):
    return AMC_LINES.index(str(k))


CASES = {
    "truncated_amc": lambda: AMC_LINES[: _frame_start(100) + 12],
    "frame_missing_bone": lambda: [l for i, l in enumerate(AMC_LINES)
                                   if not (i == _frame_start(50) + 3)],
    "text_for_number": lambda: [l.replace("ltibia 22.5608", "ltibia abc") for l in AMC_LINES],
    "unknown_bone": lambda: [l.replace("rtoes", "rtoez") if i > 40 and i < 80 else l
                             for i, l in enumerate(AMC_LINES)],
    "wrong_value_count": lambda: [l + " 1.0" if l.startswith("ltibia") else l
                                  for l in AMC_LINES],
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_amc_cli(tmp_path, capsys, case):
    bad = _write(tmp_path, "bad.amc", CASES[case]())
    out = tmp_path / "out.npz"
    rc = main(["mocap", "import", str(ASF), str(bad), "-o", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1
    assert re.search(r"bad\.amc:\d+: ", err), err
    assert "Traceback" not in err
    assert not out.exists()


def test_bad_amc_line_numbers(tmp_path):
    lines = CASES["text_for_number"]()
    bad = _write(tmp_path, "bad.amc", lines)
    with pytest.raises(InputFormatError) as e:
        read_amc(bad, read_asf(ASF))
    assert e.value.line == 1 + next(i for i, l in enumerate(lines) if "abc" in l)


@pytest.mark.parametrize("content", [b"", b"   \n\n", bytes(range(256)) * 4])
def test_empty_or_binary(tmp_path, capsys, content):
    for name in ("x.amc", "x.asf", "x.bvh"):
        p = _write(tmp_path, name, content)
        args = [str(p)] if name.endswith("bvh") else (
            [str(ASF), str(p)] if name.endswith("amc") else [str(p), str(AMC)])
        rc = main(["mocap", "import", *args, "-o", str(tmp_path / "o.npz")])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and name in err and len(err.splitlines()) == 1
        assert not (tmp_path / "o.npz").exists()


def test_bvh_wrong_channel_count(tmp_path, capsys):
    lines = list(BVH_LINES)
    i = next(k for k, l in enumerate(lines) if "CHANNELS 3" in l and k > 10)
    lines[i] = lines[i].replace("CHANNELS 3 Zrotation Yrotation Xrotation", "CHANNELS 2 Zrotation Yrotation")
    bad = _write(tmp_path, "bad.bvh", lines)
    rc = main(["mocap", "import", str(bad), "-o", str(tmp_path / "o.npz")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and re.search(r"bad\.bvh:\d+: frame 0: expected 95 values", err), err
    lines[i] = lines[i].replace("CHANNELS 2", "CHANNELS 3")  # count says 3, lists 2
    bad = _write(tmp_path, "bad2.bvh", lines)
    rc = main(["mocap", "import", str(bad), "-o", str(tmp_path / "o.npz")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and f"bad2.bvh:{i + 1}: CHANNELS says 3, lists 2" in err
    assert not (tmp_path / "o.npz").exists()


def test_missing_file_subprocess(tmp_path):
    """The installed entry point: one line, exit 2, no traceback."""
    r = subprocess.run([sys.executable, "-m", "gaitevo", "mocap", "import", str(ASF),
                        str(tmp_path / "nope.amc"), "-o", str(tmp_path / "o.npz")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().endswith("nope.amc: file not found")
    assert len(r.stderr.strip().splitlines()) == 1


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(0, len(AMC_LINES) - 1), st.sampled_from(["drop", "dup", "garble", "cut"]),
       st.text(min_size=0, max_size=8))
def test_amc_mutations_raise_only_input_errors(tmp_path, idx, op, junk):
    lines = list(AMC_LINES)
    if op == "drop":
        del lines[idx]
    elif op == "dup":
        lines.insert(idx, lines[idx])
    elif op == "garble":
        lines[idx] = lines[idx] + " " + junk
    else:
        lines = lines[:idx]
    p = _write(tmp_path, "m.amc", lines)
    try:
        m = read_amc(p, read_asf(ASF))
    except InputFormatError as e:
        assert "m.amc" in str(e) and "\n" not in str(e)
    else:
        assert all(np.all(np.isfinite(v)) for v in m.channels.values())


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.lists(st.floats(-170, 170, allow_nan=False), min_size=3, max_size=3),
                min_size=1, max_size=5))
def test_amc_values_round_trip(tmp_path, frames):
    """Written values come back exactly (in radians) for a whole skeleton."""
    sk = read_asf(ASF)
    lines = [":FULLY-SPECIFIED", ":DEGREES"]
    for k, vals in enumerate(frames, start=1):
        lines.append(str(k))
        lines.append("root 1 2 3 " + " ".join(repr(v) for v in vals))
        for name, b in sk.bones.items():
            if b.dofs:
                lines.append(name + " " + " ".join(repr(vals[i % 3]) for i in range(len(b.dofs))))
    p = _write(tmp_path, "rt.amc", lines)
    m = read_amc(p, sk)
    assert m.n_frames == len(frames)
    np.testing.assert_allclose(m.channels["lfemur"], np.deg2rad(np.array(frames)), rtol=1e-12)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(0, 200), st.sampled_from(["drop", "garble"]), st.text(min_size=1, max_size=6))
def test_bvh_header_mutations_raise_only_input_errors(tmp_path, idx, op, junk):
    lines = list(BVH_LINES[:200]) + list(BVH_LINES[200:])
    if op == "drop":
        del lines[idx]
    else:
        lines[idx] = lines[idx] + " " + junk
    p = _write(tmp_path, "m.bvh", lines)
    try:
        read_bvh(p)
    except InputFormatError as e:
        assert "m.bvh" in str(e)

"""Seeded fuzzing of everything a user hands gaitevo: ASF, AMC and BVH captures and
config files, made from the real ones by truncation, byte flips, non-finite and
extreme numbers, other encodings and wrong channel counts. Every case must end as
either a clean error (exit 2, one line, nothing written) or a success with finite
output; a damaged checkpoint must be noticed. The counts are printed (run with -s)."""

import re
import shutil

import numpy as np
import pytest
from conftest import AMC, ASF, BVH, CMU

from gaitevo.cli import main

BANDAI = CMU.parent / "more" / "dataset-1_walk_normal_001.bvh"
EXTREMES = ["nan", "inf", "-inf", "1e400", "1e308", "-1e308", "1e-300", "0", "-1", "1e6",
            "abc", "", "1e30"]
NUMBER = re.compile(r"-?\d+(\.\d+)?(e-?\d+)?")


def _mutations(data: bytes, rng, n: int):
    """``n`` mutated copies of ``data`` (bytes), each with the kind of damage done."""
    text = data.decode("latin-1")
    lines = text.splitlines()
    for _ in range(n):
        kind = rng.choice(["truncate", "flip", "number", "encoding", "line", "channels"])
        if kind == "truncate":
            yield kind, data[: int(rng.integers(0, len(data)))]
        elif kind == "flip":
            b = bytearray(data)
            for _ in range(int(rng.integers(1, 4))):
                i = int(rng.integers(0, len(b)))
                b[i] ^= int(rng.integers(1, 256))
            yield kind, bytes(b)
        elif kind == "number":
            spans = [m.span() for m in NUMBER.finditer(text[:200_000])]
            a, z = spans[int(rng.integers(0, len(spans)))]
            yield kind, (text[:a] + str(rng.choice(EXTREMES)) + text[z:]).encode("latin-1")
        elif kind == "encoding":
            enc = rng.choice(["utf-16", "utf-32", "bom", "latin"])
            if enc == "bom":
                yield kind, b"\xef\xbb\xbf" + data
            elif enc == "latin":
                yield kind, data.replace(b"root", "r\xf6\xf6t".encode("latin-1"), 1)
            else:
                yield kind, text.encode(enc)
        elif kind == "line":
            ls = list(lines)
            i = int(rng.integers(0, len(ls)))
            op = rng.choice(["drop", "dup", "junk"])
            if op == "drop":
                del ls[i]
            elif op == "dup":
                ls.insert(i, ls[i])
            else:
                ls[i] = ls[i] + " " + str(rng.choice(EXTREMES))
            yield kind, ("\n".join(ls) + "\n").encode("latin-1")
        else:  # wrong channel counts
            m = list(re.finditer(r"CHANNELS (\d)", text))
            if m:
                x = m[int(rng.integers(0, len(m)))]
                new = str((int(x.group(1)) + int(rng.integers(1, 5))) % 7)
                yield kind, (text[:x.start(1)] + new + text[x.end(1):]).encode("latin-1")
            else:  # AMC/ASF: one value more or less on a frame line
                ls = list(lines)
                i = int(rng.integers(0, len(ls)))
                ls[i] = ls[i] + " 1.0" if rng.random() < 0.5 else ls[i].rsplit(" ", 1)[0]
                yield kind, ("\n".join(ls) + "\n").encode("latin-1")


def _check(tmp_path, capsys, args, out, counts):
    try:
        rc = main(args)
    except SystemExit as e:  # argparse
        rc = e.code
    err = capsys.readouterr().err.strip().splitlines()
    errors = [ln for ln in err if ln.startswith("gaitevo: error:")]
    assert "Traceback" not in "\n".join(err)
    if rc == 2:
        assert len(errors) == 1 and not out.exists(), err
        counts["clean error"] += 1
    else:
        assert rc == 0, (rc, err)
        from gaitevo.reference import load_reference
        ref = load_reference(out)  # finite arrays, or it raises
        assert np.all(np.isfinite(ref.arrays.q))
        out.unlink()
        counts["accepted, finite"] += 1
    leftovers = [p.name for p in tmp_path.iterdir() if p.suffix in (".tmp", ".part")]
    assert not leftovers, leftovers
    counts["cases"] += 1


@pytest.mark.timeout(600)
def test_fuzz_captures(tmp_path, capsys):
    rng = np.random.default_rng(20261215)
    counts = {"cases": 0, "clean error": 0, "accepted, finite": 0}
    out = tmp_path / "o.npz"
    # The AMC cut to 250 frames (2.1 s, still a walk) keeps each case fast.
    amc = AMC.read_bytes()
    amc = amc[: amc.index(b"\n251\r\n") if b"\n251\r\n" in amc else len(amc)]
    for name, data, n in (("asf", ASF.read_bytes(), 60), ("amc", amc, 70),
                          ("bvh", BVH.read_bytes(), 70), ("bandai", BANDAI.read_bytes(), 30)):
        for kind, bad in _mutations(data, rng, n):
            f = tmp_path / {"asf": "m.asf", "amc": "m.amc"}.get(name, "m.bvh")
            f.write_bytes(bad)
            files = {"asf": [str(f), str(AMC)], "amc": [str(ASF), str(f)]}.get(name, [str(f)])
            _check(tmp_path, capsys, ["mocap", "import", *files, "-o", str(out),
                                      "--duration", "2"], out, counts)
    print(f"\ncapture fuzz: {counts}, tracebacks 0, leftovers 0")
    assert counts["cases"] == 230 and counts["clean error"] > 100


CONFIG = """name: fuzz
robot: qrio
reference:
  files: []
  duration_s: 4.0
episode:
  duration_s: 2.0
  fall:
    max_lag_m: 0.3
  perturb:
    sensor_noise: 0.01
    friction: [0.8, 1.2]
curriculum:
  start_s: 1.0
controller:
  hidden: [16]
  max_delta_rad: 0.5
algorithm:
  name: nsga2
  sigma: 0.02
  islands: 2
population: 16
generations: 3
seed: 3
backend: native
physics:
  iterations: 4
checkpoint:
  every: 2
"""


@pytest.mark.timeout(300)
def test_fuzz_configs(tmp_path, capsys):
    """Config files checked as a run checks them before it starts (``run --check``)."""
    rng = np.random.default_rng(7)
    counts = {"cases": 0, "clean error": 0, "accepted": 0}
    base = CONFIG.encode()
    for kind, bad in _mutations(base, rng, 120):
        f = tmp_path / "c.yaml"
        f.write_bytes(bad)
        try:
            rc = main(["run", str(f), "--check"])
        except SystemExit as e:
            rc = e.code
        err = capsys.readouterr()
        lines = err.err.strip().splitlines()
        assert "Traceback" not in err.err
        if rc == 2:
            assert len(lines) == 1 and lines[0].startswith("gaitevo: error:"), lines
            assert "c.yaml" in lines[0], lines  # every config error names the file
            counts["clean error"] += 1
        else:
            assert rc == 0 and "ok:" in err.out, (rc, lines)
            counts["accepted"] += 1
        counts["cases"] += 1
    assert not [p for p in tmp_path.iterdir() if p.is_dir()]  # --check makes no folder
    print(f"\nconfig fuzz: {counts}, tracebacks 0, leftovers 0")
    assert counts["clean error"] > 40 and counts["accepted"] > 5


def test_checkpoint_byte_flip_is_caught(tmp_path, capsys):
    """One flipped byte anywhere in the newest checkpoint's files: the digest catches
    it, the step is set aside with one warning, and resume ends on the same front."""
    from test_runner import SMALL, cli, front
    full = tmp_path / "full"
    r = cli("run", "configs/smoke.yaml", "--out", str(full), *SMALL)
    assert r.returncode == 0, r.stderr[-2000:]
    files = sorted(p for p in (full / "checkpoints" / "6").rglob("*") if p.is_file()
                   and p.stat().st_size > 0)
    rng = np.random.default_rng(1)
    for k, f in enumerate(files[:2]):
        run = tmp_path / f"flip{k}"
        shutil.copytree(full, run)
        target = run / f.relative_to(full)
        b = bytearray(target.read_bytes())
        b[int(rng.integers(0, len(b)))] ^= 0x40
        target.write_bytes(bytes(b))
        r = cli("resume", str(run), "--quiet")
        assert r.returncode == 0, r.stderr[-2000:]
        warnings = [ln for ln in r.stderr.splitlines() if "checkpoint 6" in ln]
        assert len(warnings) == 1 and "checksum mismatch" in warnings[0], r.stderr[-2000:]
        assert "Exception ignored" not in r.stderr
        for a, b_ in zip(front(run), front(full)):
            np.testing.assert_array_equal(a, b_)
        assert (run / "checkpoints.corrupt").is_dir()
    assert not (full / "checkpoints.corrupt").exists()  # the copies' damage stayed theirs

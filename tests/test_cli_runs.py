"""The commands around run folders: numbered folders, ``--seed``, ``resume --set``,
``gaitevo runs``, ``gaitevo compare``, ``config show --resolved``, ``config keys WORD``,
and their bad arguments (one line, exit status 2, nothing left behind)."""

import json

import numpy as np
import pytest
import yaml
from conftest import ROOT

from gaitevo.cli import main

pytestmark = pytest.mark.timeout(600)

TINY = ["--set", "population=8", "--set", "generations=2", "--set", "episode.duration_s=0.5",
        "--set", "checkpoint.every=2", "--set", "backend=native", "--quiet"]


def _one_line_error(capsys, rc, *words):
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, (w, err)


def test_run_folders_seeds_resume_runs_and_compare(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(ROOT / "configs" / "smoke.yaml"), "--seed", "3", *TINY]) == 0
    assert main(["run", str(ROOT / "configs" / "smoke.yaml"), "--seed", "3", *TINY]) == 0
    first, second = tmp_path / "runs" / "smoke", tmp_path / "runs" / "smoke-2"
    assert yaml.safe_load((second / "config.yaml").read_text())["seed"] == 3
    with np.load(first / "front.npz") as a, np.load(second / "front.npz") as b:
        np.testing.assert_array_equal(a["F"], b["F"])  # same seed, same run
    capsys.readouterr()
    # resume --set: the loop's settings, saved; anything else refused
    assert main(["resume", str(second), "--set", "generations=4", "--quiet"]) == 0
    assert yaml.safe_load((second / "config.yaml").read_text())["generations"] == 4
    capsys.readouterr()
    before = (second / "config.yaml").read_text()
    _one_line_error(capsys, main(["resume", str(second), "--set", "population=16"]),
                    "population=16", "resume changes only")
    assert (second / "config.yaml").read_text() == before
    assert main(["runs"]) == 0
    out = capsys.readouterr().out
    assert "runs/smoke " in out.replace("*", " ") and "runs/smoke-2" in out
    page = tmp_path / "cmp.html"
    assert main(["compare", str(first), str(second), "--out", str(page)]) == 0
    text = page.read_text()
    assert "runs/smoke-2" in text and "<svg" in text
    capsys.readouterr()
    _one_line_error(capsys, main(["compare", str(first), str(tmp_path)]), "not a gaitevo run")
    _one_line_error(capsys, main(["compare", str(first), "--out", str(tmp_path / "x.txt")]),
                    ".html")
    _one_line_error(capsys, main(["runs", str(tmp_path / "none")]), "no such folder")


def test_config_show_resolved_keys_word_and_evaluate_worlds(capsys):
    assert main(["config", "show", "gpu", "--resolved", "--set", "seed=5"]) == 0
    cfg = yaml.safe_load(capsys.readouterr().out)
    assert cfg["name"] == "gpu" and cfg["seed"] == 5 and cfg["physics"]["impl"] == "warp"
    assert "walker_share" in cfg and "episode" in cfg  # every key, the defaults filled in
    assert main(["config", "keys", "stride"]) == 0
    keys = [ln.split()[0] for ln in capsys.readouterr().out.splitlines()]
    assert "reference.stride_legs" in keys and "population" not in keys
    assert main(["config", "keys"]) == 0
    assert '[0.6, 1.4]' in capsys.readouterr().out  # list defaults whole
    run = ROOT / "results" / "qrio_nominal"
    assert main(["evaluate", str(run), "--json"]) == 0
    own = json.loads(capsys.readouterr().out)
    assert own["world"] == "own" and own["solution"] == 0 and not own["fell"]
    _one_line_error(capsys, main(["evaluate", str(run), "--world", "run", "--perturb", "push=5"]),
                    "--world")
    with pytest.raises(SystemExit) as e:
        main(["evaluate", str(run), "--world", "moon"])
    assert e.value.code == 2

"""The code's shape, checked: imports follow the data flow with no circle, and the
defaults a user gets by naming nothing are the shipped default run. Needs no capture."""

import ast
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "gaitevo"

#: Layers, lowest first: a module imports only from its own layer or lower ones.
LAYERS = [
    {"errors", "schema", "yamlio", "argparsing"},
    {"mocap", "robot", "policy", "objectives", "viz"},
    {"reference"},
    {"rollout"},
    {"evo"},
    {"runner"},
    {"analysis"},
    {"cli", "__main__", ""},  # "" is the package's own __init__
]


def _modules() -> dict[str, Path]:
    out = {}
    for p in PKG.rglob("*.py"):
        parts = p.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = p
    return out


def import_graph() -> dict[str, set[str]]:
    """``module -> gaitevo modules it imports``, function-level imports included."""
    mods = _modules()

    def owner(name):
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name

    graph = {m: set() for m in mods}
    for m, p in mods.items():
        pkg = m if p.name == "__init__.py" else m.rpartition(".")[0]
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                    base = ".".join(up + ([base] if base else []))
                names = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base
                         for a in node.names]
            else:
                continue
            graph[m] |= {owner(n) for n in names if n.startswith("gaitevo")} - {m, ""}
    return graph


def _cycles(graph):
    seen, stack, out = {}, [], []

    def visit(v):
        seen[v] = "open"
        stack.append(v)
        for w in sorted(graph[v]):
            if seen.get(w) == "open":
                out.append(stack[stack.index(w):] + [w])
            elif w not in seen:
                visit(w)
        stack.pop()
        seen[v] = "done"

    for v in sorted(graph):
        if v not in seen:
            visit(v)
    return out


def _layer(module: str) -> int:
    part = module.split(".")[1] if "." in module else ""
    return next(i for i, names in enumerate(LAYERS) if part in names)


def test_imports_have_no_circle():
    assert _cycles(import_graph()) == []


def test_no_stage_imports_a_later_one():
    bad = [(m, t) for m, ts in import_graph().items() for t in ts if _layer(t) > _layer(m)]
    assert bad == []


def test_the_checker_sees_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == [["a", "b", "c", "a"]]


def test_no_backend_string_tests_outside_the_registry():
    """Backends differ only inside rollout/: nothing else asks which one runs."""
    offenders = []
    for p in PKG.rglob("*.py"):
        if p.parent.name == "rollout" and p.name in ("engine.py", "mjx_backend.py",
                                                     "native_backend.py"):
            continue
        text = p.read_text()
        for needle in ('== "mjx"', '== "native"', '!= "mjx"', '!= "native"'):
            if needle in text:
                offenders.append(f"{p.relative_to(ROOT)}: {needle}")
    assert offenders == []


# ------------------------------------------------------------------ defaults


def test_an_empty_config_is_the_shipped_default():
    from gaitevo.runner.config import Config, config_from_dict, load_config
    from gaitevo.runner.shipped import config_path
    shipped = load_config(config_path("default"))
    assert config_from_dict({}) == shipped == Config()
    # The recommended run, not a toy: what the README's first command runs.
    assert (shipped.population, shipped.generations, shipped.algorithm.es) == (128, 400, "snes")
    assert shipped.curriculum.start_s == 2.0 and shipped.stop_at_walker and shipped.export


def test_algorithms_check_themselves_against_the_run():
    from gaitevo.errors import ConfigError
    from gaitevo.runner.config import config_from_dict
    with pytest.raises(ConfigError, match=r"algorithm\.islands: must split population 128"):
        config_from_dict({"algorithm": {"islands": 3}})
    with pytest.raises(ConfigError, match=r"algorithm\.weights: one weight per objective \(2\)"):
        config_from_dict({"algorithm": {"name": "cmaes", "weights": [1.0]}})
    with pytest.raises(ConfigError, match=r"algorithm\.es_weights: one weight per objective"):
        config_from_dict({"algorithm": {"es_weights": [1.0, 0.1, 0.1]}})


@pytest.mark.timeout(300)
def test_run_of_nothing_equals_run_default_bit_for_bit(tmp_path):
    """``gaitevo.run({})`` and ``gaitevo run default`` are one run (shortened alike)."""
    import gaitevo
    from gaitevo.cli import main
    short = ["population=8", "generations=2", "episode.duration_s=0.5", "export=false",
             "reference.duration_s=1.0"]
    gaitevo.run({}, out=tmp_path / "api", overrides=short, progress=False)
    args = ["run", "default", "--out", str(tmp_path / "cli"), "--quiet"]
    for s in short:
        args += ["--set", s]
    assert main(args) == 0
    assert (tmp_path / "api" / "config.yaml").read_text() == \
        (tmp_path / "cli" / "config.yaml").read_text()
    with np.load(tmp_path / "api" / "front.npz") as a, \
            np.load(tmp_path / "cli" / "front.npz") as b:
        for k in a.files:
            np.testing.assert_array_equal(a[k], b[k])

"""The configs that ship with gaitevo (package data), run by name or by path.

``gaitevo run default`` and ``gaitevo run configs/default.yaml`` are the same
run from a clone; an installed wheel has only the name. ``gaitevo config list``
and ``gaitevo config show NAME`` print them.
"""

from __future__ import annotations

from pathlib import Path

from gaitevo.errors import ConfigError

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


def is_sweep(path: Path) -> bool:
    """Whether a shipped YAML file is a sweep file (``gaitevo sweep``), not a run config."""
    import yaml
    try:
        raw = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError:
        return False
    return isinstance(raw, dict) and bool({"grid", "zip"} & set(raw))


def shipped(sweeps: bool = False) -> dict[str, Path]:
    """Shipped run config names -> files (``sweeps``: the sweep files instead)."""
    return {p.stem: p for p in sorted(CONFIGS.glob("*.yaml")) if is_sweep(p) == sweeps}


def shipped_config(name, configs: dict | None = None) -> Path | None:
    """The shipped run config a bare name means (``gpu`` or ``gpu.yaml``), or None;
    ``configs``: :func:`shipped`'s answer, where the caller has it already."""
    configs = shipped() if configs is None else configs
    name = str(name)
    stem = name.removesuffix(".yaml").removesuffix(".yml")
    return configs.get(stem) if "/" not in name and stem else None


def config_path(name_or_path) -> Path:
    """A config file from a path, or a shipped config's name (``default``)."""
    p = Path(name_or_path).expanduser()
    if p.exists() or p.suffix in (".yaml", ".yml") or "/" in str(name_or_path):
        return p
    configs = shipped()
    found = shipped_config(name_or_path, configs)
    if found is not None:
        return found
    raise ConfigError(f"no config {str(name_or_path)!r}: not a file, and not one of the shipped "
                      f"configs ({', '.join(configs)})")

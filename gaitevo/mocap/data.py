"""Captures by name: ``cmu:35_01`` and ``data:more/16_15.amc`` on a data search path.

A config or the command line can name a capture instead of giving its path:

* ``cmu:SS_TT``: CMU trial ``SS_TT`` (subject, trial): ``SS.asf`` + ``SS_TT.amc``,
  or else ``SS_TT.bvh``, looked up in each data folder, its ``cmu/`` and its
  ``subjects/SS/`` (the CMU site's layout);
* ``data:REL/PATH``: a file at that path below a data folder.

The data folders, in order: each entry of ``$GAITEVO_DATA`` (``:``-separated),
the user cache (``$GAITEVO_CACHE``, default ``~/.cache/gaitevo``, where
``gaitevo mocap fetch`` puts trials), and the workspace's sample folders
(``../shared/mocap`` and ``../shared`` beside a source checkout, so that
``data:robots/robotis_op3/scene.xml`` names the workspace's OP3). Anything else is a path: ``~``
and environment variables expand, and a relative path is relative to the
working folder (or, in a config file, to the config's folder).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from gaitevo.errors import InputFormatError

CMU_NAME = re.compile(r"cmu:(\d{1,3})_(\d{1,3})")
REPO = Path(__file__).resolve().parents[2]


def cache_dir() -> Path:
    """The user cache: ``$GAITEVO_CACHE`` or ``~/.cache/gaitevo``."""
    return Path(os.environ.get("GAITEVO_CACHE") or Path.home() / ".cache" / "gaitevo").expanduser()


def search_path() -> list[Path]:
    """Data folders, in lookup order (see the module docstring)."""
    out = [Path(p).expanduser() for p in os.environ.get("GAITEVO_DATA", "").split(os.pathsep)
           if p]
    out.append(cache_dir())
    shared = REPO.parent / "shared"
    if (REPO / "pyproject.toml").exists():
        out += [d for d in (shared / "mocap", shared) if d.is_dir()]
    return out


def data_name(path) -> str | None:
    """``data:REL`` for a file below a data folder (the first that holds it), else None."""
    p = Path(path).resolve()
    for d in search_path():
        try:
            rel = p.relative_to(d.resolve())
        except (ValueError, OSError):
            continue
        if resolve_name(f"data:{rel.as_posix()}") == [d / rel]:
            return f"data:{rel.as_posix()}"
    return None


def _cmu(subject: str, trial: str) -> list[Path]:
    subject = subject.zfill(2)
    name = f"{subject}_{trial.zfill(2)}"
    for d in search_path():
        for base in (d, d / "cmu", d / "subjects" / subject):
            asf, amc = base / f"{subject}.asf", base / f"{name}.amc"
            if asf.is_file() and amc.is_file():
                return [asf, amc]
            if (base / f"{name}.bvh").is_file():
                return [base / f"{name}.bvh"]
    raise InputFormatError(
        f"CMU trial {name} not found in {', '.join(map(str, search_path()))}; get it with "
        f"'gaitevo mocap fetch {name}', or put {subject}.asf and {name}.amc into one of these "
        "folders (or a folder named in GAITEVO_DATA)", f"cmu:{name}")


def resolve_name(name: str) -> list[Path]:
    """The file(s) a capture name or path stands for."""
    m = CMU_NAME.fullmatch(name)
    if m:
        return _cmu(*m.groups())
    if name.startswith("data:"):
        rel = name[5:]
        for d in search_path():
            if (d / rel).is_file():
                return [d / rel]
        raise InputFormatError(f"not found in {', '.join(map(str, search_path()))}", name)
    if re.fullmatch(r"[a-z]+:.*", name):
        raise InputFormatError("unknown capture name (cmu:SS_TT or data:PATH)", name)
    p = Path(os.path.expandvars(name)).expanduser()
    if not p.exists():
        raise InputFormatError("file not found", p)
    if p.is_dir():
        raise InputFormatError("is a folder, expected a capture file", p)
    return [p]


def resolve_files(files) -> list[Path]:
    """``reference.files`` (names or paths) as paths: ``[bvh]``, ``[asf, amc]`` or ``[npz]``."""
    out: list[Path] = []
    for f in files:
        out += resolve_name(str(f))
    return out

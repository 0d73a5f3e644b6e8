"""One error type for every bad input the user can hand us.

The CLI turns a :class:`GaitevoError` into one line on stderr and a non-zero
exit, with no traceback. Library code raises it with the file (and line, or
config key) that is at fault, so the message alone tells the user what to fix.
"""

from __future__ import annotations

import os


class GaitevoError(Exception):
    """A user-facing error: ``"<where>: <what>"`` in one line."""

    def __init__(self, message: str, where: str | os.PathLike | None = None,
                 line: int | None = None):
        self.where = None if where is None else str(where)
        self.line = line
        self.message = message
        if self.where is None:
            text = message
        elif line is None:
            text = f"{self.where}: {message}"
        else:
            text = f"{self.where}:{line}: {message}"
        super().__init__(text)


class InputFormatError(GaitevoError):
    """A malformed mocap, reference or checkpoint file."""


class ConfigError(GaitevoError):
    """An unknown key, a wrong type or an out-of-range value in a config."""


def read_yaml_mapping(path, error_cls=InputFormatError, what: str = "file") -> dict:
    """A YAML file that must hold a mapping; ``error_cls`` names file and line on failure."""
    from pathlib import Path

    import yaml
    path = Path(path)
    if not path.exists():
        raise error_cls("file not found", path)
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        raise error_cls(f"invalid YAML: {getattr(e, 'problem', e)}", path,
                        None if mark is None else mark.line + 1) from None
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise error_cls(f"a {what} must be a mapping of keys", path)
    return raw

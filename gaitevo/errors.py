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


def warn(message: str) -> None:
    """One line on stderr, ``gaitevo: warning: <message>``: something the user should
    know that does not stop the work."""
    import sys
    print(f"gaitevo: warning: {message}", file=sys.stderr)

"""Line-oriented reading shared by the text capture formats (ASF, AMC, BVH): line
numbers for error messages, and numbers checked at the edge where they are read."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gaitevo.errors import InputFormatError


class Lines:
    """Line iterator that remembers line numbers, for error messages."""

    def __init__(self, path: Path):
        self.path = path
        try:
            raw = path.read_bytes()
        except FileNotFoundError:
            raise InputFormatError("file not found", path) from None
        except IsADirectoryError:
            raise InputFormatError("is a directory, expected a file", path) from None
        if not raw.strip():
            raise InputFormatError("file is empty", path)
        if b"\x00" in raw[:4096]:
            raise InputFormatError("binary data, expected a text file", path)
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            text = raw.decode("latin-1")
        self.lines = text.splitlines()
        self.i = 0

    def error(self, message: str, line: int | None = None) -> InputFormatError:
        return InputFormatError(message, self.path, self.i if line is None else line)

    def next(self) -> str | None:
        """Next non-empty, non-comment line (stripped), or None at EOF."""
        while self.i < len(self.lines):
            s = self.lines[self.i].strip()
            self.i += 1
            if s and not s.startswith("#"):
                return s
        return None

    def peek(self) -> str | None:
        j = self.i
        s = self.next()
        self.i = j
        return s


#: No number in a capture file is larger than this (lengths in file units, angles in
#: degrees): anything beyond is a damaged file, not a measurement.
MAX_ABS = 1e6


def floats(lines: Lines, tokens: list[str], n: int | None, what: str) -> np.ndarray:
    """Numbers of one line: each finite and within :data:`MAX_ABS`."""
    if n is not None and len(tokens) < n:
        raise lines.error(f"{what}: expected {n} numbers, got {len(tokens)}")
    try:
        vals = np.array([float(t) for t in (tokens if n is None else tokens[:n])])
    except ValueError:
        bad = next(t for t in tokens if not is_float(t))
        raise lines.error(f"{what}: {bad!r} is not a number") from None
    bad = ~np.isfinite(vals) | (np.abs(vals) > MAX_ABS)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise lines.error(f"{what}: {tokens[k]!r} is not a finite number of at most "
                          f"{MAX_ABS:g}")
    return vals


def is_float(t: str) -> bool:
    try:
        float(t)
        return True
    except ValueError:
        return False

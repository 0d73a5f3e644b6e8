"""Strict YAML for config and robot files: one clear line for every way a file is bad.

``read_yaml_mapping`` refuses, naming the file (and line where there is one): a
missing file, a folder, binary data, text that is not UTF-8 (UTF-16 and the
like included), invalid YAML, a key given twice in one mapping (plain YAML
keeps the last silently), an empty file (unless allowed) and a top level that
is not a mapping.
"""

from __future__ import annotations

import os
from pathlib import Path

import yaml


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys."""


def _mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            hash(key)
        except TypeError:
            continue  # the base constructor reports it
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"key {key!r} appears twice (first on line {seen[key] + 1})",
                key_node.start_mark)
        seen[key] = key_node.start_mark.line
    return loader.construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)

MAX_BYTES = 16 << 20


def read_text(path: Path, error_cls, max_bytes: int = MAX_BYTES) -> str:
    """A small UTF-8 text file's contents, or ``error_cls`` naming the file."""
    if not path.exists():
        raise error_cls("file not found", path)
    if path.is_dir():
        raise error_cls("is a folder, expected a file", path)
    try:
        size = path.stat().st_size
        if size > max_bytes:
            raise error_cls(f"file of {size / 2**20:.0f} MiB; a config is at most "
                            f"{max_bytes >> 20} MiB", path)
        raw = path.read_bytes()
    except OSError as e:
        raise error_cls(f"cannot read ({e.strerror or type(e).__name__})", path) from None
    if b"\x00" in raw:
        raise error_cls("binary data (or UTF-16), expected UTF-8 text", path)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise error_cls(f"not UTF-8 text (byte {e.start})", path) from None


def read_yaml_mapping(path: str | os.PathLike, error_cls, what: str = "file",
                      allow_empty: bool = False) -> dict:
    """The mapping a YAML file holds; ``error_cls(message, path, line)`` on failure."""
    path = Path(path)
    text = read_text(path, error_cls)
    try:
        raw = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise error_cls(f"invalid YAML: {problem}", path,
                        None if mark is None else mark.line + 1) from None
    if raw is None:
        if not allow_empty:
            raise error_cls(f"the {what} is empty", path)
        raw = {}
    if not isinstance(raw, dict):
        raise error_cls(f"a {what} must be a mapping of keys", path)
    return raw

"""The config vocabulary every stage uses: documented fields, checks, one error type.

gaitevo's config is the stages' own frozen dataclasses nested in
:class:`gaitevo.runner.config.Config`: there is no second copy of any field.
A field is declared with :func:`param`, which records its unit and a one-line
description next to the default (``gaitevo config keys`` lists them), and a dataclass checks its own values in a ``check(self)`` method
that calls :func:`require`. :func:`validate` runs every ``check`` of a tree,
innermost first, and reports the first failure with its dotted key::

    @dataclasses.dataclass(frozen=True)
    class FallConfig:
        tilt_rad: float = param(0.8, "rad", "torso tilt from vertical that is a fall")

        def check(self):
            require(0 < self.tilt_rad < math.pi, "tilt_rad", "must be in (0, pi)")

``validate(EpisodeConfig(fall=FallConfig(tilt_rad=-1)))`` raises
``ConfigError("fall.tilt_rad: must be in (0, pi)")``.
"""

from __future__ import annotations

import dataclasses
import math

from gaitevo.errors import ConfigError


def param(default=dataclasses.MISSING, unit: str = "", doc: str = "", *,
          allow_inf: bool = False, max_value: float | None = None):
    """A dataclass field with its unit and description in its metadata.

    Args:
      default: the default value (immutable: tuples, not lists).
      unit: SI unit (``"s"``, ``"rad"``, ``"m"``, ``"N"``) or ``""`` when unitless.
      doc: one line a user reads in ``gaitevo config keys``.
      allow_inf: whether the typed loader accepts ``.inf`` for this float
        (only where infinity means "no limit"); NaN is never accepted.
      max_value: the largest number the loader accepts (before ``check``), for
        limits that protect the machine (sizes, lengths).
    """
    meta = {"unit": unit, "doc": doc, "allow_inf": allow_inf, "max_value": max_value}
    return dataclasses.field(default=default, metadata=meta)


class Invalid(ValueError):
    """A failed :func:`require`: ``key`` relative to the dataclass that checks."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}")
        self.key, self.message = key, message


def require(cond, key: str, message: str) -> None:
    """Raise :class:`Invalid` for ``key`` unless ``cond``."""
    if not cond:
        raise Invalid(key, message)


def finite(*xs) -> bool:
    """Whether every number in ``xs`` is finite (a float, an int or a bool)."""
    return all(isinstance(x, (int, float)) and math.isfinite(x) for x in xs)


def validate(obj, prefix: str = ""):
    """Run ``check()`` of ``obj`` and of every dataclass inside it (innermost
    first); return ``obj``. Raises :class:`ConfigError` with the dotted key."""
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            validate(v, f"{prefix}{f.name}.")
    check = getattr(obj, "check", None)
    if check is not None:
        try:
            check()
        except Invalid as e:
            raise ConfigError(f"{prefix}{e.key}: {e.message}") from None
    return obj


def describe(cls, prefix: str = "", values=None) -> list[tuple[str, str, str, object]]:
    """``(dotted key, unit, description, default)`` of every leaf field of a
    config dataclass, nested ones included (a nested section lists its default
    instance's values); ``values``: an instance whose values are the defaults."""
    out = []
    for f in dataclasses.fields(cls):
        default = getattr(values, f.name) if values is not None else (
            f.default if f.default is not dataclasses.MISSING else None)
        if dataclasses.is_dataclass(default):
            out += describe(type(default), f"{prefix}{f.name}.", default)
        else:
            out.append((prefix + f.name, f.metadata.get("unit", ""), f.metadata.get("doc", ""),
                        default))
    return out

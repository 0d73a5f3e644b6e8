"""JAX's persistent compilation cache, on where gaitevo compiles (runs, exports,
evaluations).

Every process compiles its programs again: the MJX episode (35-80 s on a CPU or
a GPU), the evolution's ``ask`` and ``tell``, the native backend's perturbation
sampler (2 s a kind of world). With JAX's persistent cache a machine's second
run, a resume, a sweep's next member or an export loads them from disk instead
(on an H200: the first generation at 7-10 s against 81 s). A cached program is
the same compiled code, so the numbers are the same.

Where: JAX's own setting if there is one (``JAX_COMPILATION_CACHE_DIR`` or
``jax.config``'s ``jax_compilation_cache_dir``), else
``$XDG_CACHE_HOME/gaitevo/xla`` (``~/.cache/gaitevo/xla``; an entry is 0.1-5 MB, a
program of each shape a run compiles, with no bound: delete the folder to empty it).
``GAITEVO_XLA_CACHE=0`` turns it off.
"""

from __future__ import annotations

import os
from pathlib import Path


def default_dir() -> Path:
    """``$XDG_CACHE_HOME/gaitevo/xla``, or ``~/.cache/gaitevo/xla``."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "gaitevo" / "xla"


def enable() -> str | None:
    """Turn the cache on for this process (module docstring): its folder (made by
    JAX at the first entry), or None where it is off. Effective only before the
    process's first compile, so the command line calls it first thing."""
    import jax
    if os.environ.get("GAITEVO_XLA_CACHE", "1").strip().lower() in ("0", "false", "no", "off"):
        return None
    if jax.config.jax_compilation_cache_dir:  # the user's: as they set it
        return jax.config.jax_compilation_cache_dir
    path = default_dir()
    jax.config.update("jax_compilation_cache_dir", str(path))
    return str(path)

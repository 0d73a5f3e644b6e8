"""How much memory a run would take, checked before anything is allocated.

The estimate counts what grows with the config: each episode's simulation
state (an ``mjx.Data`` per lane for MJX, with the scan's temporaries, about
three copies; an ``mjData`` per simulation natively), the native backend's
per-step sensor noise, and the population's arrays (weights of parents and
offspring, their objectives, the algorithm's copies). It is an order of
magnitude, not a promise; the check refuses only configs well beyond what the
machine has, with the number.
"""

from __future__ import annotations

import os


from gaitevo.errors import ConfigError


def estimate_bytes(engine) -> int:
    """Bytes a run of ``engine`` needs, about."""
    pb, ev = engine.pb, engine.ev
    pop = sum(m.cfg.population for m in engine.members)
    episodes = pop * pb.episode.trials + engine.extra_E
    population = 4 * pop * pb.n_params * 8
    return int(episodes * ev.impl.episode_bytes() + population
               + 4 * pb.reference.arrays.q.size * 8)


def available_bytes(evaluator) -> int:
    """What the evaluating devices hold: the accelerators' memory for a backend
    with devices that report it (MJX on a GPU), else RAM."""
    devices = getattr(evaluator.impl, "devices", None)
    if devices is not None:
        try:
            devs = devices()
            stats = devs[0].memory_stats() or {}
            if stats.get("bytes_limit"):
                return int(stats["bytes_limit"]) * len(devs)
        except Exception:  # noqa: BLE001 - no memory stats on this platform
            pass
    return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))


def _human(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"):
        if n < 1024 or unit == "EiB":
            return f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} EiB"


def check_memory(engine) -> None:
    need, have = estimate_bytes(engine), available_bytes(engine.ev)
    if need > 0.8 * have:
        cfg = engine.members[0].cfg
        raise ConfigError(f"population {cfg.population} x {cfg.episode.trials} trials of "
                          f"{engine.pb.episode_s:g} s would need about {_human(need)}; this "
                          f"machine has {_human(have)} (lower population or episode.trials)")

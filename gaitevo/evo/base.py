r"""One ask/tell protocol for every search algorithm, and the registry that names them.

An algorithm is built from its config dataclass (a subclass of
:class:`AlgorithmConfig`, the YAML section ``algorithm``) by a factory
``factory(cfg, pop_size, n_dims, lo, hi)`` and offers, as evosax does::

    state = algo.init(X0, F0, key)         # evaluated first population X0[N, D], F0[N, M]
    X, state = algo.ask(key, state)        # the next N candidates
    state = algo.tell(state, X, F, key)    # their objectives F[N, M] (minimised)

States are pytrees with ``X``, ``F``, ``rank`` (0 = the first front of what the
algorithm keeps) and ``generation``, so one loop (:func:`run`, or the runner's
checkpointed loop) drives any of them, and a ``lax.scan`` can hold a whole run.
NaN objectives count as failed evaluations (worst). Registering one::

    register_algorithm("toy", ToyConfig, lambda cfg, n, d, lo, hi: Toy(cfg, n, d, lo, hi))

after which ``algorithm: {name: toy, ...}`` selects it in any config.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, NamedTuple, Protocol

import jax

from gaitevo.schema import finite, param, require


@dataclasses.dataclass(frozen=True)
class AlgorithmConfig:
    """Settings every algorithm shares (the search space of the weights)."""

    name: str = param("nsga2", "", "the algorithm (gaitevo.evo.ALGORITHMS)")
    weight_bound: float = param(3.0, "", "every weight stays in [-weight_bound, weight_bound]")
    init_sigma: float = param(0.3, "", "std of the first population around the no-correction "
                              "controller")

    def check(self):
        require(self.name in ALGORITHMS, "name", f"one of {', '.join(ALGORITHMS)}")
        require(finite(self.weight_bound) and 0 < self.weight_bound <= 1e3, "weight_bound",
                "must be finite, in (0, 1000]")
        require(finite(self.init_sigma) and 0 <= self.init_sigma <= 1e3, "init_sigma",
                "must be finite, in [0, 1000]")

    def check_run(self, population: int, objectives: tuple[str, ...]) -> None:
        """Check these settings against the run they serve (``population``
        controllers a generation, ``objectives``); raise through
        :func:`~gaitevo.schema.require` with keys relative to this section.
        An algorithm with constraints of that kind overrides it."""


class Algorithm(Protocol):
    def init(self, X, F, key=None) -> Any: ...

    def ask(self, key, state) -> tuple[jax.Array, Any]: ...

    def tell(self, state, X, F, key=None) -> Any: ...


class AlgorithmEntry(NamedTuple):
    config: type
    factory: Callable  # (cfg, pop_size, n_dims, lo, hi) -> Algorithm


ALGORITHMS: dict[str, AlgorithmEntry] = {}


def register_algorithm(name: str, config: type, factory: Callable) -> None:
    """Make ``algorithm: {name: NAME}`` build ``factory(cfg, pop_size, n_dims, lo, hi)``
    from a ``config`` (an :class:`AlgorithmConfig` subclass) read from YAML."""
    if not (dataclasses.is_dataclass(config) and issubclass(config, AlgorithmConfig)):
        raise TypeError("an algorithm's config must be an AlgorithmConfig dataclass")
    ALGORITHMS[name] = AlgorithmEntry(config, factory)


def config_class(name: str) -> type:
    """The config dataclass of algorithm ``name`` (AlgorithmConfig if unknown,
    whose check then names the valid ones)."""
    entry = ALGORITHMS.get(name)
    return entry.config if entry else AlgorithmConfig


def make_algorithm(cfg: AlgorithmConfig, pop_size: int, n_dims: int, lo: float | None = None,
                   hi: float | None = None) -> Algorithm:
    """The algorithm ``cfg`` describes; bounds default to ``±cfg.weight_bound``."""
    b = cfg.weight_bound
    return ALGORITHMS[cfg.name].factory(cfg, pop_size, n_dims, -b if lo is None else lo,
                                        b if hi is None else hi)


def run(algo: Algorithm, key, state, evaluate, generations: int):
    """``generations`` ask/evaluate/tell steps as one ``lax.scan``; ``evaluate(X,
    key) -> F`` must be a JAX function. Generation ``g`` uses ``split(key)[g]``."""
    def gen(s, k):
        ka, ke, kt = jax.random.split(k, 3)
        X, s = algo.ask(ka, s)
        return algo.tell(s, X, evaluate(X, ke), kt), None

    state, _ = jax.lax.scan(gen, state, jax.random.split(key, generations))
    return state

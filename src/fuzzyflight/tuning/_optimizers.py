"""Optimisers behind one ask/tell interface, all searching the unit box ``[0, 1]^n``.

The driver evaluates the start point itself, calls :meth:`Optimizer.start` with it, then
alternates :meth:`Optimizer.ask` (a block of candidates, evaluated in one batched simulation)
and :meth:`Optimizer.tell` (their costs). Costs are finite (see :mod:`._cost`).

========= ===================================================================================
method    what
========= ===================================================================================
``lahc``  Late Acceptance Hill Climbing, ``K`` chains (:mod:`fuzzyflight.optim`, 2017 form),
          one candidate per chain per iteration, Gaussian one-coordinate neighbour move
``random`` uniform random search in the box (NumPy ``Generator``)
``cma``   CMA-ES (the ``cma`` package, bounds handled by its ``BoundTransform``)
``tpe``   Tree-structured Parzen Estimator (Optuna's ``TPESampler``), ``batch`` trials per ask
========= ===================================================================================
"""

from __future__ import annotations

import abc
import math
from typing import Any

import numpy as np

from ..core.errors import ConfigError


class Optimizer(abc.ABC):
    """Common interface. ``batch`` is the number of candidates evaluated together."""

    name: str = ""

    def __init__(self, n: int, *, batch: int = 1, seed: int = 0, **options: Any):
        if int(batch) != batch or batch < 1:
            raise ConfigError(f"batch (chains) must be an integer >= 1, got {batch!r}")
        self.n, self.batch, self.seed = int(n), int(batch), int(seed)
        self.options = options
        self.n_told = 0

    @abc.abstractmethod
    def start(self, x0: np.ndarray, c0: float) -> None:
        """The evaluated start point (unit box) and its cost."""

    @abc.abstractmethod
    def ask(self) -> np.ndarray:
        """Candidates to evaluate next, shape ``(m, n)`` inside ``[0, 1]``."""

    def tell(self, X: np.ndarray, costs: np.ndarray) -> dict[str, Any]:
        """Report the costs of the last :meth:`ask`; returns per-candidate info (e.g. ``accepted``)."""
        self.n_told += len(costs)
        return {}

    def stats(self) -> dict[str, float]:
        """Running statistics for the progress display (e.g. ``accept_rate``)."""
        return {}


class LAHC(Optimizer):
    """``K = batch`` LAHC chains (Burke & Bykov 2017 form) from the same start.

    Options: ``history_length`` (L, default 20), ``step_fraction`` (neighbour σ as a fraction of
    the unit range, default 0.1), ``variant`` ("2017"), ``neighbour`` ("one").
    """

    name = "lahc"

    def __init__(
        self,
        n,
        *,
        batch=1,
        seed=0,
        history_length: int = 20,
        step_fraction: float = 0.1,
        variant: str = "2017",
        neighbour: str = "one",
    ):
        super().__init__(n, batch=batch, seed=seed)
        import jax

        self.L, self.step_fraction, self.variant, self.neighbour = history_length, step_fraction, variant, neighbour
        self._key = jax.random.PRNGKey(self.seed)
        self.state = None
        self.n_proposed = 0
        self.n_accepted = 0

    def start(self, x0, c0):
        from ..optim import lahc_init

        X = np.broadcast_to(np.asarray(x0, dtype=float), (self.batch, self.n))
        self.state = lahc_init(
            X,
            np.full(self.batch, c0),
            (np.zeros(self.n), np.ones(self.n)),
            history_length=self.L,
            step_fraction=self.step_fraction,
            variant=self.variant,
            neighbour=self.neighbour,
        )

    def ask(self):
        import jax

        from ..optim import lahc_propose

        self._key, sub = jax.random.split(self._key)
        return np.asarray(lahc_propose(self.state, sub))

    def tell(self, X, costs):
        from ..optim import lahc_accept

        super().tell(X, costs)
        before = np.asarray(self.state.n_accepted)
        self.state = lahc_accept(self.state, np.asarray(X), np.asarray(costs))
        accepted = np.asarray(self.state.n_accepted) > before
        self.n_proposed += len(costs)
        self.n_accepted += int(accepted.sum())
        return {"accepted": accepted}

    def stats(self):
        return {"accept_rate": self.n_accepted / max(self.n_proposed, 1)}


class RandomSearch(Optimizer):
    """Uniform samples in the box, ``batch`` per ask (``numpy.random.default_rng(seed)``)."""

    name = "random"

    def __init__(self, n, *, batch=1, seed=0):
        super().__init__(n, batch=batch, seed=seed)
        self.rng = np.random.default_rng(self.seed)

    def start(self, x0, c0):
        pass

    def ask(self):
        return self.rng.uniform(0.0, 1.0, size=(self.batch, self.n))


class CMAES(Optimizer):
    """CMA-ES from the ``cma`` package; one generation per ask.

    Options: ``sigma0`` (initial step in the unit box, default 0.2), ``popsize`` (default cma's
    ``4 + ⌊3 ln n⌋`` rounded up to a multiple of ``batch``). The last generation is skipped if it
    does not fit in the remaining budget.
    """

    name = "cma"

    def __init__(self, n, *, batch=1, seed=0, sigma0: float = 0.2, popsize: int | None = None):
        super().__init__(n, batch=batch, seed=seed)
        self.sigma0 = sigma0
        default = 4 + int(3 * math.log(max(n, 2)))
        # a whole number of batches: no padded (wasted) slots in the batched simulations
        self.popsize = popsize or max(2, self.batch * math.ceil(default / self.batch))
        self.es = None

    def start(self, x0, c0):
        import cma

        opts = {
            "bounds": [0.0, 1.0],
            "seed": self.seed + 1,
            "popsize": self.popsize,
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
            "tolx": 1e-12,
            "tolfun": 0.0,
            "tolfunhist": 0.0,
            "tolstagnation": 10**9,
            "maxiter": 10**9,
        }
        x0 = np.asarray(x0, dtype=float)
        if self.n == 1:  # cma needs n >= 2; search a dummy second coordinate
            x0 = np.append(x0, 0.5)
        self.es = cma.CMAEvolutionStrategy(x0, self.sigma0, opts)

    def ask(self):
        self._last = self.es.ask()
        return np.clip(np.asarray(self._last, dtype=float), 0.0, 1.0)[:, : self.n]

    def tell(self, X, costs):
        super().tell(X, costs)
        self.es.tell(self._last, [float(c) for c in costs])
        return {}

    def stats(self):
        return {"sigma": float(self.es.sigma)} if self.es is not None else {}


class TPE(Optimizer):
    """Optuna's TPE sampler (``multivariate=True``), ``batch`` trials asked before telling.

    Options: ``n_startup_trials`` (default 10).
    """

    name = "tpe"

    def __init__(self, n, *, batch=1, seed=0, n_startup_trials: int = 10):
        super().__init__(n, batch=batch, seed=seed)
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        self._optuna = optuna
        sampler = optuna.samplers.TPESampler(
            seed=self.seed, n_startup_trials=n_startup_trials, multivariate=True, constant_liar=self.batch > 1
        )
        self.study = optuna.create_study(direction="minimize", sampler=sampler)
        self.dist = {f"x{i}": optuna.distributions.FloatDistribution(0.0, 1.0) for i in range(self.n)}
        self._trials: list = []

    def start(self, x0, c0):
        t = self._optuna.trial.create_trial(
            params={f"x{i}": float(v) for i, v in enumerate(x0)}, distributions=self.dist, value=float(c0)
        )
        self.study.add_trial(t)

    def ask(self):
        self._trials = [self.study.ask(self.dist) for _ in range(self.batch)]
        return np.array([[tr.params[f"x{i}"] for i in range(self.n)] for tr in self._trials])

    def tell(self, X, costs):
        super().tell(X, costs)
        for tr, c in zip(self._trials, costs):
            self.study.tell(tr, float(c))
        return {}


METHODS: dict[str, type[Optimizer]] = {c.name: c for c in (LAHC, RandomSearch, CMAES, TPE)}


def make_optimizer(method: str, n: int, *, batch: int = 1, seed: int = 0, **options: Any) -> Optimizer:
    """An optimiser by name (see :data:`METHODS`), options passed to its constructor."""
    if method not in METHODS:
        raise ConfigError(f"unknown tuning method {method!r}; known: {', '.join(METHODS)}")
    try:
        return METHODS[method](n, batch=batch, seed=seed, **options)
    except TypeError as e:
        raise ConfigError(f"bad option for method {method!r}: {e}") from None

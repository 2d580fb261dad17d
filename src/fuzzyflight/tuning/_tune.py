"""The tuning driver: batched evaluation of candidates, history, Ctrl-C handling, outputs.

One round = one :meth:`Optimizer.ask`: its candidates (e.g. one per LAHC chain) are split into
blocks of ``batch`` controllers and each block is simulated in **one** batched simulation
(:func:`fuzzyflight.core.sim.batch_metrics`, the block's gains × the cost's noise seeds as one
:class:`~fuzzyflight.core.sim.Batch`): the cost terms are metric kinds computed inside the jitted simulation
(no log reaches the host), then weighted and penalised by :mod:`._cost`. Every block has the same size (the
last one is padded with copies), so the simulation is compiled once.

The budget counts candidate evaluations after the start point (which is evaluated first, once).
For LAHC with ``K`` chains that is ``budget // K`` iterations.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import math
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ..core.errors import ConfigError
from ..core.run_setup import signal_table
from ..core.sim import Batch, batch_metrics
from ..scenarios import Scenario, load
from ._cost import CostSpec, cost_from_dict, cost_plan, default_cost, load_cost, penalised
from ._grad import GRADIENT_METHODS, NON_SMOOTH, ClosedLoopCost, gradient_search
from ._optimizers import METHODS, Optimizer, make_optimizer
from ._space import SearchSpace

#: Every ``--method`` of ``fuzzyflight tune``: the derivative-free optimisers, then the gradient ones.
TUNE_METHODS = (*METHODS, *GRADIENT_METHODS)

_TRUNCATABLE = ("random", "tpe")


def _as_scenario(s: Scenario | str | Path) -> Scenario:
    return s if isinstance(s, Scenario) else load(s)


def _as_cost(cost: CostSpec | Mapping | str | Path | None, scenario: Scenario) -> CostSpec:
    if cost is None:
        return default_cost(scenario)
    if isinstance(cost, CostSpec):
        return cost
    if isinstance(cost, Mapping):
        return cost_from_dict(cost.get("cost", cost))
    return load_cost(cost)


class Evaluator:
    """Costs of candidate gain vectors (unit box) by batched simulation.

    Parameters
    ----------
    space
        The search space (its controller is the base one for the main scenario).
    scenarios
        Main scenario first, then the cost's extra scenarios.
    cost
        The cost (resolved here against the logged signal names).
    seeds
        Noise seeds of every candidate.
    batch
        Controllers per batched simulation.
    """

    def __init__(
        self, space: SearchSpace, scenarios: list[Scenario], cost: CostSpec, seeds: tuple[int, ...], batch: int
    ):
        self.space, self.batch, self.seeds = space, int(batch), tuple(int(s) for s in seeds)
        self.runs = []
        name = space.controller.name
        for i, sc in enumerate(scenarios):
            plant = sc.true_plant()
            setup = sc.setup(plant)
            base = space.controller if i == 0 else sc.controller(name)
            units = {f"{g}.{n}": u for g, n, u, _ in signal_table(plant, base, setup)}
            try:
                resolved = cost.resolved(list(units))
            except ConfigError as e:
                raise e.located(f"cost (scenario {sc.name!r})") from None
            self.runs.append((sc, plant, setup, base, resolved, cost_plan(resolved, units)))
        self.cost = self.runs[0][4]
        self.n_sims = 0

    def __call__(self, U: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Costs ``(m,)``, term values ``(m, n_terms)`` and divergence flags ``(m,)`` of ``U`` ``(m, n)``."""
        U = np.atleast_2d(np.asarray(U, dtype=float))
        m = U.shape[0]
        costs, terms, bad = [], [], []
        S = len(self.seeds)
        for i in range(0, m, self.batch):
            rows = U[i : i + self.batch]
            k = rows.shape[0]
            padded = np.concatenate([rows, np.repeat(rows[-1:], self.batch - k, axis=0)]) if k < self.batch else rows
            per_c, per_t, per_b = [], [], []
            for _sc, plant, setup, base, spec, plan in self.runs:
                per_row = [self.space.gains(u) for u in padded]
                gains = {k: [g[k] for g in per_row] * S for k in per_row[0]}
                seeds = np.repeat(np.asarray(self.seeds, dtype=np.int64), self.batch)
                bm = batch_metrics(plant, base, setup, Batch(seeds=seeds, gains=gains), plan)
                self.n_sims += len(seeds)
                vals = np.stack([bm.values[n] for n in plan.names], axis=-1)
                c, tv = penalised(spec, vals, bm.status, bm.t_fail, setup.timing.duration)
                per_c.append(c.reshape(S, self.batch))
                per_t.append(tv.reshape(S, self.batch, -1))
                per_b.append((np.asarray(bm.status) != 0).reshape(S, self.batch))
            C = np.concatenate(per_c)  # (n_runs, batch)
            agg = C.max(axis=0) if self.cost.aggregate == "max" else C.mean(axis=0)
            costs.append(agg[:k])
            terms.append(np.concatenate(per_t).mean(axis=0)[:k])
            bad.append(np.concatenate(per_b).any(axis=0)[:k])
        return np.concatenate(costs), np.concatenate(terms), np.concatenate(bad)


@dataclasses.dataclass
class TuneResult:
    """Outcome of :func:`tune`.

    Attributes
    ----------
    history
        One row per evaluation: ``eval`` (0 = start point), ``round`` (0 = start; for LAHC the
        iteration), ``slot`` (chain), ``cost``, ``best`` (running best), ``diverged``,
        ``accepted`` (LAHC), ``wall_s``, ``term.<label>`` (unweighted cost terms),
        ``gain.<name>`` (physical gain values).
    """

    controller: str
    scenario: str
    method: str
    space: SearchSpace
    cost: CostSpec
    best_unit: np.ndarray
    best_cost: float
    initial_cost: float
    history: pd.DataFrame
    n_evaluations: int
    n_rounds: int
    wall_time: float
    interrupted: bool
    settings: dict[str, Any]

    @property
    def best_gains(self) -> dict[str, Any]:
        """The best gains, ``{gain: value}`` (arrays as nested lists)."""
        return self.space.gains(self.best_unit)

    def evaluations_to(self, fraction: float = 0.95) -> int:
        """Evaluations (after the start point) until the running best first achieved ``fraction`` of
        the final improvement ``initial_cost − best_cost`` (0 if there was none)."""
        return int(self._first(fraction)["eval"])

    def rounds_to(self, fraction: float = 0.95) -> int:
        """Rounds (LAHC: iterations) until ``fraction`` of the final improvement."""
        return int(self._first(fraction)["round"])

    def _first(self, fraction: float):
        h = self.history
        gain = self.initial_cost - self.best_cost
        if not gain > 0:
            return h.iloc[0]
        target = self.initial_cost - fraction * gain
        return h[h["best"] <= target + 1e-12 * abs(target)].iloc[0]

    def gains_toml(self) -> str:
        """The best gains as a gains file (``fuzzyflight run --gains``)."""
        meta = dict(
            controller=self.controller,
            scenario=self.scenario,
            method=self.method,
            best_cost=self.best_cost,
            initial_cost=self.initial_cost,
            evaluations=self.n_evaluations,
            interrupted=self.interrupted,
            seed=int(self.settings.get("seed", 0)),
            created=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        )
        lines = ["# written by fuzzyflight tune; use with: fuzzyflight run SCENARIO --gains THIS_FILE", "[meta]"]
        lines += [f"{k} = {_toml_value(v)}" for k, v in meta.items()]
        lines += ["", f"[controller.{_toml_key(self.controller)}]"]
        lines += [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in self.best_gains.items()]
        return "\n".join(lines) + "\n"

    def summary(self) -> dict[str, Any]:
        """JSON-compatible summary (settings, space, cost, result)."""
        return dict(
            controller=self.controller,
            scenario=self.scenario,
            method=self.method,
            settings=self.settings,
            space=self.space.describe(),
            cost=self.cost.to_dict(),
            initial_cost=self.initial_cost,
            best_cost=self.best_cost,
            best_gains=self.best_gains,
            evaluations=self.n_evaluations,
            rounds=self.n_rounds,
            wall_time_s=self.wall_time,
            interrupted=self.interrupted,
            evaluations_to_95=self.evaluations_to(0.95),
            rounds_to_95=self.rounds_to(0.95),
        )

    def write(self, out: str | Path, *, plot: bool = True) -> dict[str, Path]:
        """Write ``best_gains.toml``, ``history.parquet``, ``summary.json`` and ``convergence.png``."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        files = {"gains": out / "best_gains.toml", "history": out / "history.parquet", "summary": out / "summary.json"}
        files["gains"].write_text(self.gains_toml())
        self.history.to_parquet(files["history"], index=False)
        files["summary"].write_text(json.dumps(self.summary(), indent=1, default=float))
        if plot:
            files["plot"] = out / "convergence.png"
            plot_convergence(self.history, files["plot"], title=f"{self.method}: {self.controller} on {self.scenario}")
        return files


def _toml_key(k: str) -> str:
    return k if k.replace("-", "").replace("_", "").isalnum() else json.dumps(k)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return "nan" if math.isnan(f) else ("inf" if f == math.inf else ("-inf" if f == -math.inf else repr(f)))
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return json.dumps(str(v))


def plot_convergence(history: pd.DataFrame, path: str | Path, *, title: str = "") -> Path:
    """Convergence plot: every evaluation's cost and the running best against evaluations."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    ok = ~history["diverged"].to_numpy(bool)
    ax.scatter(history["eval"][ok], history["cost"][ok], s=6, alpha=0.35, label="candidate")
    if (~ok).any():
        ax.scatter(
            history["eval"][~ok], history["cost"][~ok], s=10, marker="x", color="red", label="diverged (penalised)"
        )
    ax.step(history["eval"], history["best"], where="post", color="k", lw=1.5, label="best so far")
    if (history["cost"] > 0).all():
        ax.set_yscale("log")
    ax.set_xlabel("evaluations")
    ax.set_ylabel("cost")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def tune(
    controller: str,
    scenario: Scenario | str | Path,
    *,
    method: str = "lahc",
    budget: int = 200,
    chains: int = 1,
    history_length: int = 20,
    step_fraction: float = 0.1,
    seed: int = 0,
    cost: CostSpec | Mapping | str | Path | None = None,
    bounds: Mapping | str | Path | None = None,
    options: Mapping[str, Any] | None = None,
    progress: bool = False,
    out: str | Path | None = None,
    callback: Callable[[dict[str, Any]], None] | None = None,
) -> TuneResult:
    """Tune the gains of ``controller`` on ``scenario``.

    Parameters
    ----------
    controller
        Registered controller name; its base configuration is the scenario's ``[controller.NAME]``.
    scenario
        Scenario object, built-in name or TOML path.
    method
        ``"lahc"`` (default), ``"random"``, ``"cma"``, ``"tpe"``, or a gradient method
        ``"adam"``, ``"lbfgs"`` (:mod:`._grad`; ``options``: ``learning_rate`` (Adam, default
        0.05 in the logistic coordinates), ``checkpoint`` (default ``True``)).
    budget
        Candidate evaluations after the start point (each averaged over the cost's seeds/scenarios);
        for a gradient method, gradient steps (one forward and one backward simulation each).
    chains
        Candidates simulated together: LAHC chains ``K``; the batch size of the other methods.
    history_length, step_fraction
        LAHC ``L`` and neighbour σ (fraction of each coordinate's unit range).
    seed
        Seed of the optimiser (the simulation seeds are the cost's ``seeds`` or the scenario's).
    cost
        A :class:`CostSpec`, a ``[cost]`` dict, a cost file, or ``None`` (:func:`default_cost`).
    bounds
        A bounds file or dict overriding the declared tuning bounds (see :mod:`._space`).
    options
        Extra optimiser options (e.g. ``{"sigma0": 0.3}`` for CMA-ES).
    progress
        Show a live progress bar (round, best cost, acceptance rate).
    out
        If given, write the outputs there (:meth:`TuneResult.write`).
    callback
        Called after every round with ``{round, evaluations, best_cost, stats}``; raising
        ``KeyboardInterrupt`` in it stops like Ctrl-C.

    Ctrl-C (``KeyboardInterrupt``) stops after the current round; the result (and the files, with
    ``out``) then holds the best gains so far and ``interrupted=True``.
    """
    sc = _as_scenario(scenario)
    if int(budget) != budget or budget < 0:
        raise ConfigError(f"budget must be an integer >= 0, got {budget!r}")
    if int(chains) != chains or chains < 1:
        raise ConfigError(f"chains must be an integer >= 1, got {chains!r}")
    if int(seed) != seed or seed < 0:
        raise ConfigError(f"seed must be an integer >= 0, got {seed!r}")
    spec = _as_cost(cost, sc)
    base = sc.controller(controller)
    space = SearchSpace.from_controller(base, bounds)
    extra = [_as_scenario(s) for s in spec.scenarios]
    seeds = spec.seeds or (sc.spec.seed,)
    opts = dict(options or {})
    if method == "lahc":
        opts = {"history_length": history_length, "step_fraction": step_fraction, **opts}
    gradient = method in GRADIENT_METHODS
    if gradient:
        bad = sorted(set(opts) - {"learning_rate", "checkpoint"})
        if bad:
            raise ConfigError(f"bad option for method {method!r}: {bad[0]!r} (known: learning_rate, checkpoint)")
    else:
        opt: Optimizer = make_optimizer(method, space.n, batch=chains, seed=seed, **opts)
    evaluator = Evaluator(space, [sc, *extra], spec, seeds, batch=chains)
    labels = evaluator.cost.labels
    settings = dict(
        method=method,
        budget=int(budget),
        chains=int(chains),
        seed=int(seed),
        seeds=list(seeds),
        history_length=int(history_length) if method == "lahc" else None,
        step_fraction=float(step_fraction) if method == "lahc" else None,
        options=opts,
        scenarios=[sc.name, *[s.name for s in extra]],
    )

    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    best = {"cost": math.inf, "u": None}

    def record(rnd: int, U, C, T, D, info):
        acc = info.get("accepted")
        X = space.to_physical(U)
        for j in range(len(C)):
            if C[j] < best["cost"]:
                best["cost"], best["u"] = float(C[j]), np.array(U[j])
            row = {
                "eval": len(rows),
                "round": rnd,
                "slot": j,
                "cost": float(C[j]),
                "best": best["cost"],
                "diverged": bool(D[j]),
                "accepted": (bool(acc[j]) if acc is not None else None),
                "wall_s": time.perf_counter() - t0,
            }
            row.update({f"term.{lab}": float(T[j, i]) for i, lab in enumerate(labels)})
            row.update({f"gain.{name}": float(X[j, i]) for i, name in enumerate(space.names)})
            rows.append(row)

    from ..core.progress import progress_bar

    interrupted = False
    n_rounds = 0
    u0 = space.initial()
    if gradient:
        return _gradient_tune(
            controller, sc, method, space, evaluator, seeds, int(budget), opts, settings, progress, out, callback
        )
    with progress_bar(
        int(budget), f"tune {controller} ({method}, {chains} chain{'s' if chains > 1 else ''})", enabled=progress
    ) as bar:
        try:
            C0, T0, D0 = evaluator(u0[None, :])
            record(0, u0[None, :], C0, T0, D0, {})
            opt.start(u0, float(C0[0]))
            used = 0
            while used < budget:
                U = opt.ask()
                remaining = budget - used
                if len(U) > remaining:
                    if method not in _TRUNCATABLE:
                        break
                    U = U[:remaining]
                C, T, D = evaluator(U)
                info = opt.tell(U, C)
                n_rounds += 1
                used += len(C)
                record(n_rounds, U, C, T, D, info)
                st = opt.stats()
                label = f"round {n_rounds}  best {best['cost']:.5g}"
                if "accept_rate" in st:
                    label += f"  accepted {st['accept_rate']:.0%}"
                bar.update(advance=len(C), status=label)
                if callback is not None:
                    callback(dict(round=n_rounds, evaluations=used, best_cost=best["cost"], stats=st))
        except KeyboardInterrupt:
            interrupted = True
    if best["u"] is None:  # interrupted before the start point was evaluated
        raise KeyboardInterrupt
    hist = pd.DataFrame(rows)
    result = TuneResult(
        controller=controller,
        scenario=sc.name,
        method=method,
        space=space,
        cost=evaluator.cost,
        best_unit=best["u"],
        best_cost=best["cost"],
        initial_cost=float(rows[0]["cost"]),
        history=hist,
        n_evaluations=len(rows) - 1,
        n_rounds=n_rounds,
        wall_time=time.perf_counter() - t0,
        interrupted=interrupted,
        settings=settings,
    )
    if out is not None:
        result.write(out)
    return result


def _gradient_tune(controller, sc, method, space, evaluator, seeds, budget, opts, settings, progress, out, callback):
    """:func:`tune` with ``adam`` or ``lbfgs``: ``budget`` gradient steps (each one forward and
    backward closed loop per seed and scenario) through :mod:`._grad`."""
    from ..core.progress import progress_bar

    cost = ClosedLoopCost(
        space, [r[:5] for r in evaluator.runs], evaluator.cost, seeds, checkpoint=bool(opts.get("checkpoint", True))
    )
    labels = evaluator.cost.labels
    # what the gradient cannot see, and the smooth kind to use instead (reported, never substituted)
    settings["non_smooth"] = {
        term.kind: NON_SMOOTH[term.kind] for term in evaluator.cost.terms if term.kind in NON_SMOOTH
    }
    rows: list[dict[str, Any]] = []
    best = {"cost": math.inf, "u": None}
    t0 = time.perf_counter()
    interrupted = False

    with progress_bar(budget, f"tune {controller} ({method})", enabled=progress) as bar:

        def record(k, u, c, terms, diverged):
            if c < best["cost"] and not diverged:
                best["cost"], best["u"] = float(c), np.array(u)
            x = space.to_physical(u)
            row = {
                "eval": len(rows),
                "round": k,
                "slot": 0,
                "cost": float(c),
                "best": best["cost"] if best["u"] is not None else float(c),
                "diverged": bool(diverged),
                "accepted": None,
                "wall_s": time.perf_counter() - t0,
            }
            row.update(
                {f"term.{lab}": (float(terms[i]) if terms is not None else math.nan) for i, lab in enumerate(labels)}
            )
            row.update({f"gain.{name}": float(x[i]) for i, name in enumerate(space.names)})
            rows.append(row)
            if k > 0:
                bar.update(advance=1, status=f"step {k}  best {best['cost']:.5g}")
                if callback is not None:
                    callback(dict(round=k, evaluations=k, best_cost=best["cost"], stats={}))

        try:
            info = gradient_search(
                cost,
                space.initial(),
                method=method,
                steps=budget,
                learning_rate=float(opts.get("learning_rate", 0.05)),
                record=record,
            )
        except KeyboardInterrupt:
            interrupted = True
            info = {"status": "interrupted", "steps": len(rows) - 1, "halvings": None}
    if not rows:
        raise KeyboardInterrupt
    if best["u"] is None:  # the start itself diverged
        best["u"], best["cost"] = np.array(space.initial()), float(rows[0]["cost"])
    settings = dict(
        settings, status=info["status"], halvings=info["halvings"], learning_rate=float(opts.get("learning_rate", 0.05))
    )
    result = TuneResult(
        controller=controller,
        scenario=sc.name,
        method=method,
        space=space,
        cost=evaluator.cost,
        best_unit=best["u"],
        best_cost=best["cost"],
        initial_cost=float(rows[0]["cost"]),
        history=pd.DataFrame(rows),
        n_evaluations=len(rows) - 1,
        n_rounds=int(info["steps"]),
        wall_time=time.perf_counter() - t0,
        interrupted=interrupted,
        settings=settings,
    )
    if out is not None:
        result.write(out)
    return result


def compare_methods(
    controller: str,
    scenario: Scenario | str | Path,
    methods: tuple[str, ...] = ("lahc", "random", "cma", "tpe"),
    *,
    budget: int = 200,
    chains: int = 1,
    seed: int = 0,
    progress: bool = False,
    **kw: Any,
) -> tuple[pd.DataFrame, dict[str, TuneResult]]:
    """Tune with each method on the same budget, cost and start point.

    Returns a table with one row per method: best cost, its improvement over the start, the
    evaluations needed to reach 95 % of that method's final improvement, and the wall time.
    """
    rows, results = [], {}
    for m in methods:
        r = tune(controller, scenario, method=m, budget=budget, chains=chains, seed=seed, progress=progress, **kw)
        results[m] = r
        rows.append(
            dict(
                method=m,
                initial_cost=r.initial_cost,
                best_cost=r.best_cost,
                improvement=1.0 - r.best_cost / r.initial_cost if r.initial_cost else float("nan"),
                evaluations=r.n_evaluations,
                evals_to_95=r.evaluations_to(0.95),
                wall_time_s=r.wall_time,
                diverged=int(r.history["diverged"].sum()),
            )
        )
    return pd.DataFrame(rows), results

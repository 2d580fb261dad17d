"""Tuning costs as configuration: a weighted sum of metric kinds, computed by the one metric
layer (:mod:`fuzzyflight.core.metrics`), inside the jitted batched simulation.

A cost term is a metric entry with a ``weight``: any registered metric kind (the core's
``ise``, ``iae``, ``itae``, ``rmse``, ``overshoot``, ``ripple``, ``saturation_time``,
``control_energy``, ``total_variation``, ``settling_time``, ... and a plugin's own) with that
kind's options (``t_start``, ``t_end``, ``window``, ``lower``, ``upper``, ``band``, ...). Its
value is the metric combined over the term's signals: summed, except ``rmse`` and
``estimation_error``, which combine as the norm √Σv² (the combined RMSE √(mean Σ_j e_j²)).

``references`` default to ``ref.<name>`` for each signal ``group.<name>`` of a tracking kind.
Signal names follow the one rule of :func:`fuzzyflight.core.run_setup.resolve_signal` (``q`` is
``state.q``).

Divergence: a run whose status is not ``completed`` (non-finite or out of bounds) costs
``divergence_penalty · (2 − t_fail/T)`` — finite, at least the penalty, and larger the earlier
it failed. A completed run costs ``min(J, divergence_penalty)``, so every completed run ranks
before every diverged one and no cost is ever NaN or infinite (a completed run whose ``J`` is
not finite costs ``2·divergence_penalty``). Terms of weight 0 are reported, never added.

Several scenarios or noise seeds: the tuner averages the per-run costs (``aggregate = "mean"``)
or takes the worst (``"max"``).

TOML form (a ``[cost]`` table, e.g. in ``fuzzyflight tune --cost FILE``)::

    [cost]
    divergence_penalty = 1.0e4
    seeds = [0, 1]                  # noise seeds averaged over (default: the scenario's seed)
    scenarios = ["other.toml"]      # extra scenarios averaged with the main one (optional)
    [[cost.terms]]
    kind = "ise"
    signals = ["state.x", "state.y", "state.z"]
    weight = 1.0
    [[cost.terms]]
    kind = "overshoot"
    signals = ["state.z"]
    weight = 0.5
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..core import registry
from ..core import tomlio as _toml
from ..core.errors import ConfigError
from ..core.metrics import MetricOptions, MetricPlan, parse_metric
from ..core.run_setup import resolve_signal

__all__ = [
    "CostTerm",
    "CostSpec",
    "cost_from_dict",
    "load_cost",
    "default_cost",
    "evaluate_cost",
    "cost_plan",
    "penalised",
    "DEFAULT_PENALTY",
]

DEFAULT_PENALTY = 1.0e6
_COMMON = ("kind", "signals", "references", "weight")
_RESERVED = ("per_signal", "aggregate", "aggregate_name", "name")  # set by the term itself


@dataclasses.dataclass(frozen=True, init=False)
class CostTerm:
    """One weighted term of the cost: a metric kind, its signals (and references), its weight and
    the kind's own options (``CostTerm("ripple", sigs, weight=1e-4, t_start=10.0, window=3.0)``)."""

    kind: str
    signals: tuple[str, ...]
    references: tuple[str, ...]
    weight: float
    options: tuple[tuple[str, Any], ...]

    def __init__(
        self,
        kind: str,
        signals: tuple[str, ...] | list[str],
        references: tuple[str, ...] | list[str] = (),
        weight: float = 1.0,
        **options: Any,
    ):
        reserved = sorted(set(options) & set(_RESERVED))
        if reserved:
            raise ConfigError(
                "unknown key (a cost term is one value: its signals are combined)", key=f"cost.terms.{reserved[0]}"
            )
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "signals", tuple(signals))
        object.__setattr__(self, "references", tuple(references))
        object.__setattr__(self, "weight", float(weight))
        object.__setattr__(self, "options", tuple(sorted((k, v) for k, v in options.items() if v is not None)))

    @property
    def label(self) -> str:
        return f"{self.kind}({','.join(s.split('.', 1)[-1] for s in self.signals)})"

    def metric(self, name: str | None = None, *, key: str = "cost.terms.0") -> MetricOptions:
        """The term as a metric entry: one row (``name``, default the label) combining the signals."""
        combine = "norm" if self.kind in ("rmse", "estimation_error") else "sum"
        entry = dict(
            kind=self.kind,
            signals=list(self.signals),
            per_signal=False,
            aggregate=combine,
            aggregate_name=name or self.label,
            **dict(self.options),
        )
        if self.references:
            entry["references"] = list(self.references)
        return parse_metric(entry, key=key)


@dataclasses.dataclass(frozen=True)
class CostSpec:
    """A tuning cost: terms, divergence penalty, and the runs it is averaged over.

    Attributes
    ----------
    terms
        Weighted terms, summed.
    divergence_penalty
        Finite cost scale of a diverged run (see the module docstring).
    seeds
        Noise seeds each candidate is simulated with (``()``: the scenario's seed).
    scenarios
        Extra scenarios (names or paths) averaged with the main one.
    aggregate
        ``"mean"`` or ``"max"`` over scenarios × seeds.
    """

    terms: tuple[CostTerm, ...]
    divergence_penalty: float = DEFAULT_PENALTY
    seeds: tuple[int, ...] = ()
    scenarios: tuple[str, ...] = ()
    aggregate: str = "mean"

    def __post_init__(self):
        if not self.terms:
            raise ConfigError("a cost needs at least one term", key="cost.terms")
        if not (math.isfinite(self.divergence_penalty) and self.divergence_penalty > 0):
            raise ConfigError(
                f"divergence_penalty must be a finite number > 0, got {self.divergence_penalty}",
                key="cost.divergence_penalty",
            )
        if self.aggregate not in ("mean", "max"):
            raise ConfigError(f"aggregate must be 'mean' or 'max', got {self.aggregate!r}", key="cost.aggregate")
        for s in self.seeds:
            if int(s) != s or s < 0:
                raise ConfigError(f"seeds must be integers >= 0, got {s!r}", key="cost.seeds")
        for i, t in enumerate(self.terms):
            if not (math.isfinite(t.weight) and t.weight >= 0):
                raise ConfigError(f"weight must be a finite number >= 0, got {t.weight}", key=f"cost.terms.{i}.weight")
            if t.kind not in registry.metric_kinds():
                raise ConfigError(
                    f"unknown cost term kind {t.kind!r}; known (metric kinds): {', '.join(registry.metric_kinds())}",
                    key=f"cost.terms.{i}.kind",
                )

    @property
    def labels(self) -> list[str]:
        return [t.label for t in self.terms]

    def resolved(self, signal_names: list[str]) -> "CostSpec":
        """Check the terms against a run's signal names (full names, the one resolver rule) and
        fill in default references (``ref.<name>`` for tracking kinds)."""
        known = list(signal_names)
        terms = []
        for i, t in enumerate(self.terms):
            key = f"cost.terms.{i}"
            sigs = tuple(_resolve(s, known, f"{key}.signals") for s in t.signals)
            refs: tuple[str, ...] = ()
            if registry.metric_kind(t.kind).tracking:
                raw = t.references or tuple("ref." + s.split(".", 1)[-1] for s in sigs)
                if len(raw) != len(sigs):
                    raise ConfigError(f"{len(sigs)} signals but {len(raw)} references", key=f"{key}.references")
                refs = tuple(_resolve(r, known, f"{key}.references") for r in raw)
            terms.append(CostTerm(t.kind, sigs, refs, t.weight, **dict(t.options)))
        out = dataclasses.replace(self, terms=tuple(terms))
        cost_plan(out, {k: "-" for k in known})  # every term valid for its kind, every signal known
        return out

    def to_dict(self) -> dict[str, Any]:
        """TOML/JSON-compatible form (the ``[cost]`` table)."""
        d: dict[str, Any] = dict(divergence_penalty=self.divergence_penalty, aggregate=self.aggregate)
        if self.seeds:
            d["seeds"] = list(self.seeds)
        if self.scenarios:
            d["scenarios"] = list(self.scenarios)
        d["terms"] = []
        for t in self.terms:
            row = dict(kind=t.kind, signals=list(t.signals), weight=t.weight)
            if t.references:
                row["references"] = list(t.references)
            row.update(dict(t.options))
            d["terms"].append(row)
        return d


def _resolve(name: str, known: list[str], key: str) -> str:
    try:
        return resolve_signal(name, known)
    except ConfigError as e:
        raise ConfigError(e.detail, key=key) from None


# -- parsing ---------------------------------------------------------------------------------
_SPEC_KEYS = {"terms", "divergence_penalty", "seeds", "scenarios", "aggregate"}


def cost_from_dict(data: Mapping[str, Any], *, source: str | None = None) -> CostSpec:
    """Validate a cost given as a dictionary (the content of a ``[cost]`` table)."""

    def err(msg, key):
        return ConfigError(msg, source=source, key=key)

    extra = set(data) - _SPEC_KEYS
    if extra:
        raise err(f"unknown key (expected {', '.join(sorted(_SPEC_KEYS))})", f"cost.{sorted(extra)[0]}")
    raw_terms = data.get("terms")
    if not isinstance(raw_terms, list) or not raw_terms:
        raise err("expected a non-empty list of [[cost.terms]]", "cost.terms")
    terms = []
    kinds = registry.metric_kinds()
    for i, t in enumerate(raw_terms):
        key = f"cost.terms.{i}"
        if not isinstance(t, dict):
            raise err("expected a table", key)
        kind = t.get("kind")
        if kind not in kinds:
            raise err(f"unknown cost term kind {kind!r}; known (metric kinds): {', '.join(kinds)}", f"{key}.kind")
        sigs = t.get("signals")
        if isinstance(sigs, str):
            sigs = [sigs]
        if not isinstance(sigs, list) or not sigs or not all(isinstance(s, str) for s in sigs):
            raise err("expected a non-empty list of signal names", f"{key}.signals")
        refs = t.get("references", [])
        if isinstance(refs, str):
            refs = [refs]
        w = t.get("weight", 1.0)
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not (math.isfinite(w) and w >= 0):
            raise err(f"weight must be a finite number >= 0, got {w!r}", f"{key}.weight")
        options = {k: v for k, v in t.items() if k not in _COMMON}
        for k in _RESERVED:
            if k in options:
                raise err("unknown key (a cost term is one value: its signals are combined)", f"{key}.{k}")
        term = CostTerm(kind, tuple(sigs), tuple(refs), float(w), **options)
        try:
            term.metric(key=key)  # the kind's own options model checks the rest
        except ConfigError as e:
            if not (e.key or "").endswith(".references"):  # default references are filled in later
                raise e.located(source) from None
        terms.append(term)
    try:
        return CostSpec(
            terms=tuple(terms),
            divergence_penalty=float(data.get("divergence_penalty", DEFAULT_PENALTY)),
            seeds=tuple(int(s) for s in data.get("seeds", [])),
            scenarios=tuple(str(s) for s in data.get("scenarios", [])),
            aggregate=str(data.get("aggregate", "mean")),
        )
    except ConfigError as e:
        raise e.located(source) from None
    except (TypeError, ValueError) as e:
        raise err(f"bad value: {e}", "cost") from None


def load_cost(path: str | Path) -> CostSpec:
    """Read a cost file: TOML with a ``[cost]`` table (see the module docstring)."""
    data = _toml.read(path, "cost file")
    if set(data) != {"cost"}:
        raise ConfigError("expected one [cost] table", source=str(path))
    return cost_from_dict(data["cost"], source=str(path))


def default_cost(scenario) -> CostSpec:
    """The default cost of a scenario: ISE of the tracking error of every tracked signal.

    Tracked signals are those of the scenario's ``rmse`` metrics; failing that, every
    ``state.<name>`` that has a reference ``ref.<name>``.
    """
    sigs: list[str] = []
    refs: list[str] = []
    for m in scenario.spec.metrics:
        if m.kind == "rmse" and m.references:
            for s, r in zip(m.signals, m.references):
                if s not in sigs:
                    sigs.append(s)
                    refs.append(r)
    if not sigs:
        cls = scenario.plant_class()
        ref_names = {s.name for s in scenario.reference().signals()}
        sigs = [f"state.{s.name}" for s in cls.state_signals if s.name in ref_names]
        refs = [f"ref.{s.split('.', 1)[1]}" for s in sigs]
    if not sigs:
        raise ConfigError(f"scenario {scenario.name!r} tracks no signal; give a cost (--cost FILE)")
    return CostSpec(terms=(CostTerm(kind="ise", signals=tuple(sigs), references=tuple(refs)),))


# -- evaluation: the metric layer, then the divergence penalty ------------------------------------
def cost_plan(spec: CostSpec, units: Mapping[str, str]) -> MetricPlan:
    """The metric plan of a resolved cost: row ``term<i>`` is the value of term ``i``."""
    return MetricPlan(
        [t.metric(f"term{i}", key=f"cost.terms.{i}") for i, t in enumerate(spec.terms)], units, key="cost.terms"
    )


def penalised(spec: CostSpec, values, status, t_fail, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Costs ``(B,)`` and cleaned term values ``(B, n_terms)`` from unweighted term values
    ``(B, n_terms)`` and the run status (see the module docstring)."""
    P = spec.divergence_penalty
    vals = np.atleast_2d(np.asarray(values, dtype=float))
    w = np.asarray([t.weight for t in spec.terms])
    with np.errstate(invalid="ignore", over="ignore"):
        J = np.sum(np.where(w > 0, w * vals, 0.0), axis=-1)
    t_fail = np.asarray(t_fail, dtype=float)
    frac = np.clip(np.where(np.isfinite(t_fail), t_fail / duration, 0.0), 0.0, 1.0)
    diverged = np.asarray(status) != 0
    ok = np.isfinite(J) & ~diverged
    cost = np.where(ok, np.minimum(np.where(ok, J, 0.0), P), P * (2.0 - np.where(diverged, frac, 0.0)))
    return cost, np.where(np.isfinite(vals), vals, P)


def evaluate_cost(spec: CostSpec, t, signals: Mapping[str, Any], status, t_fail, duration: float):
    """Costs of a batch of runs from their logs.

    Parameters
    ----------
    spec
        A cost resolved against the trajectory's signal names (:meth:`CostSpec.resolved`).
    t
        Log times ``(N,)``.
    signals
        ``{name: (B, N)}`` (at least the signals the terms read).
    status, t_fail
        Run status codes and failure times ``(B,)``.
    duration
        Simulated duration ``T`` [s].

    Returns
    -------
    cost : float64 (B,)
        Always finite.
    terms : float64 (B, n_terms)
        Unweighted term values (non-finite ones replaced by the penalty).
    """
    plan = cost_plan(spec, {k: "-" for k in signals})
    return penalised(spec, plan.batch(np.asarray(t, dtype=float), signals), status, t_fail, duration)

"""Tuning costs as configuration, computed as one jitted JAX function of batched signals.

A cost is a weighted sum of terms, each a functional of logged signals on the window
``[t_start, t_end]`` (rectangle rule on the uniform log grid, ``e = y − r``):

=================== ==================================================== ====================
kind                value (summed over the term's signals)                needs
=================== ==================================================== ====================
``ise``             ∫ e² dt                                              signals, references
``iae``             ∫ |e| dt                                             signals, references
``itae``            ∫ (t − t_start) |e| dt                               signals, references
``rmse``            √(mean Σ_j e_j²)  (combined over the signals)        signals, references
``overshoot``       max(0, max s·(y − r)), s = sign(r − y) at t_start    signals, references
``ripple``          peak-to-peak of u − moving average of u (``window``) signals
``saturation_time`` time with the command saturated: outside             signals (``cmd.*``)
                    [``lower``, ``upper``] or, without bounds, ≠ the
                    applied ``input.*``
``control_energy``  ∫ u² dt                                              signals
``total_variation`` Σ |Δu|                                               signals
=================== ==================================================== ====================

``references`` default to ``ref.<name>`` for each signal ``group.<name>``. A short signal name
(``q``) means the unique signal of that name, preferring ``state.q`` over ``meas.q``/``ref.q``.

Divergence: a run whose status is not ``completed`` (non-finite or out of bounds) costs
``divergence_penalty · (2 − t_fail/T)`` — finite, at least the penalty, and larger the earlier
it failed. A completed run costs ``min(J, divergence_penalty)``, so every completed run ranks
before every diverged one and no cost is ever NaN or infinite.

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
import functools
import math
from pathlib import Path
from typing import Any, Mapping

import jax
import jax.numpy as jnp
import numpy as np

from .. import _toml
from ..errors import ConfigError

TRACKING = ("ise", "iae", "itae", "rmse", "overshoot")
SIGNAL_ONLY = ("ripple", "saturation_time", "control_energy", "total_variation")
KINDS = TRACKING + SIGNAL_ONLY
DEFAULT_PENALTY = 1.0e6


@dataclasses.dataclass(frozen=True)
class CostTerm:
    """One weighted term of the cost (see the module docstring for the kinds)."""

    kind: str
    signals: tuple[str, ...]
    references: tuple[str, ...] = ()
    weight: float = 1.0
    t_start: float = 0.0
    t_end: float | None = None
    window: float = 1.0
    lower: float | None = None
    upper: float | None = None

    @property
    def label(self) -> str:
        return f"{self.kind}({','.join(s.split('.', 1)[-1] for s in self.signals)})"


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
            raise ConfigError(f"divergence_penalty must be a finite number > 0, got {self.divergence_penalty}",
                              key="cost.divergence_penalty")
        if self.aggregate not in ("mean", "max"):
            raise ConfigError(f"aggregate must be 'mean' or 'max', got {self.aggregate!r}", key="cost.aggregate")
        for s in self.seeds:
            if int(s) != s or s < 0:
                raise ConfigError(f"seeds must be integers >= 0, got {s!r}", key="cost.seeds")

    @property
    def labels(self) -> list[str]:
        return [t.label for t in self.terms]

    def resolved(self, signal_names: list[str]) -> "CostSpec":
        """Check the signal names against a trajectory's and fill in default references."""
        known = set(signal_names)
        terms = []
        for i, t in enumerate(self.terms):
            key = f"cost.terms.{i}"
            sigs = tuple(_resolve(s, known, f"{key}.signals") for s in t.signals)
            refs: tuple[str, ...] = ()
            if t.kind in TRACKING:
                raw = t.references or tuple("ref." + s.split(".", 1)[-1] for s in sigs)
                if len(raw) != len(sigs):
                    raise ConfigError(f"{len(sigs)} signals but {len(raw)} references", key=f"{key}.references")
                refs = tuple(_resolve(r, known, f"{key}.references") for r in raw)
            elif t.kind == "saturation_time" and t.lower is None and t.upper is None:
                refs = tuple(_resolve("input." + s.split(".", 1)[-1], known, f"{key}.signals") for s in sigs)
            terms.append(dataclasses.replace(t, signals=sigs, references=refs))
        return dataclasses.replace(self, terms=tuple(terms))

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
            if t.t_start:
                row["t_start"] = t.t_start
            for k in ("t_end", "lower", "upper"):
                if getattr(t, k) is not None:
                    row[k] = getattr(t, k)
            if t.kind == "ripple":
                row["window"] = t.window
            d["terms"].append(row)
        return d


def _resolve(name: str, known: set[str], key: str) -> str:
    if name in known:
        return name
    hits = [k for k in known if k.split(".", 1)[-1] == name]
    if len(hits) == 1:
        return hits[0]
    primary = [k for k in hits if not k.startswith(("ref.", "meas."))]  # "q": the state, not its measurement
    if len(primary) == 1:
        return primary[0]
    if not hits:
        raise ConfigError(f"no signal named {name!r}; known: {', '.join(sorted(known))}", key=key)
    raise ConfigError(f"signal name {name!r} is ambiguous: use one of {', '.join(sorted(hits))}", key=key)


# -- parsing ---------------------------------------------------------------------------------
_TERM_KEYS = {f.name for f in dataclasses.fields(CostTerm)}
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
    for i, t in enumerate(raw_terms):
        key = f"cost.terms.{i}"
        if not isinstance(t, dict):
            raise err("expected a table", key)
        bad = set(t) - _TERM_KEYS
        if bad:
            raise err(f"unknown key (expected {', '.join(sorted(_TERM_KEYS))})", f"{key}.{sorted(bad)[0]}")
        kind = t.get("kind")
        if kind not in KINDS:
            raise err(f"unknown cost term kind {kind!r}; known: {', '.join(KINDS)}", f"{key}.kind")
        sigs = t.get("signals")
        if isinstance(sigs, str):
            sigs = [sigs]
        if not isinstance(sigs, list) or not sigs or not all(isinstance(s, str) for s in sigs):
            raise err("expected a non-empty list of signal names", f"{key}.signals")
        refs = t.get("references", [])
        if isinstance(refs, str):
            refs = [refs]
        for k in ("weight", "t_start", "t_end", "window", "lower", "upper"):
            v = t.get(k)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v)):
                raise err(f"expected a number, got {v!r}", f"{key}.{k}")
        w = float(t.get("weight", 1.0))
        if not (math.isfinite(w) and w >= 0):
            raise err(f"weight must be a finite number >= 0, got {w}", f"{key}.weight")
        terms.append(CostTerm(kind=kind, signals=tuple(sigs), references=tuple(refs), weight=w,
                              t_start=float(t.get("t_start", 0.0)),
                              t_end=None if t.get("t_end") is None else float(t["t_end"]),
                              window=float(t.get("window", 1.0)),
                              lower=None if t.get("lower") is None else float(t["lower"]),
                              upper=None if t.get("upper") is None else float(t["upper"])))
    try:
        return CostSpec(terms=tuple(terms),
                        divergence_penalty=float(data.get("divergence_penalty", DEFAULT_PENALTY)),
                        seeds=tuple(int(s) for s in data.get("seeds", [])),
                        scenarios=tuple(str(s) for s in data.get("scenarios", [])),
                        aggregate=str(data.get("aggregate", "mean")))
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


# -- evaluation (pure JAX) ---------------------------------------------------------------------
def _window(t, term: CostTerm):
    m = t >= term.t_start - 1e-12
    if term.t_end is not None:
        m = m & (t <= term.t_end + 1e-12)
    return m


def _moving_average(u, n):
    k = jnp.ones(n)
    return jnp.convolve(u, k, mode="same") / jnp.convolve(jnp.ones_like(u), k, mode="same")


def _term_value(term: CostTerm, t, sig: dict[str, jax.Array], log_dt: float) -> jax.Array:
    """Value of one term for one run (signals of shape (N,))."""
    dt = t[1] - t[0] if t.shape[0] > 1 else jnp.asarray(1.0)
    m = _window(t, term)
    total = jnp.zeros(())
    if term.kind == "rmse":
        sq = sum((sig[s] - sig[r]) ** 2 for s, r in zip(term.signals, term.references))
        return jnp.sqrt(jnp.sum(jnp.where(m, sq, 0.0)) / jnp.maximum(jnp.sum(m), 1))
    for j, s in enumerate(term.signals):
        y = sig[s]
        if term.kind in ("ise", "iae", "itae", "overshoot"):
            e = y - sig[term.references[j]]
            if term.kind == "ise":
                v = jnp.sum(jnp.where(m, e**2, 0.0)) * dt
            elif term.kind == "iae":
                v = jnp.sum(jnp.where(m, jnp.abs(e), 0.0)) * dt
            elif term.kind == "itae":
                v = jnp.sum(jnp.where(m, (t - term.t_start) * jnp.abs(e), 0.0)) * dt
            else:
                i0 = jnp.argmax(m)
                sgn = jnp.sign(-e[i0])
                sgn = jnp.where(sgn == 0, 1.0, sgn)
                v = jnp.maximum(jnp.max(jnp.where(m, sgn * e, -jnp.inf)), 0.0)
        elif term.kind == "ripple":
            n = max(int(round(term.window / log_dt)), 1)
            d = y - _moving_average(y, n)
            v = jnp.where(jnp.any(m), jnp.max(jnp.where(m, d, -jnp.inf)) - jnp.min(jnp.where(m, d, jnp.inf)), 0.0)
        elif term.kind == "saturation_time":
            if term.lower is None and term.upper is None:
                ua = sig[term.references[j]]
                sat = jnp.abs(y - ua) > 1e-9 * (1.0 + jnp.abs(y))
            else:
                lo = -jnp.inf if term.lower is None else term.lower
                hi = jnp.inf if term.upper is None else term.upper
                sat = (y < lo) | (y > hi)
            v = jnp.sum(sat & m) * dt
        elif term.kind == "control_energy":
            v = jnp.sum(jnp.where(m, y**2, 0.0)) * dt
        else:  # total_variation
            v = jnp.sum(jnp.where(m[1:] & m[:-1], jnp.abs(jnp.diff(y)), 0.0))
        total = total + v
    return total


def needed_signals(spec: CostSpec) -> list[str]:
    """The signals a (resolved) cost reads."""
    out: list[str] = []
    for t in spec.terms:
        for s in (*t.signals, *t.references):
            if s not in out:
                out.append(s)
    return out


@functools.lru_cache(maxsize=64)
def _compiled(spec: CostSpec, duration: float, log_dt: float):
    P = spec.divergence_penalty

    def one(t, sig, status, t_fail):
        vals = jnp.stack([_term_value(term, t, sig, log_dt) for term in spec.terms])
        weights = jnp.asarray([term.weight for term in spec.terms])
        J = jnp.sum(weights * vals)
        frac = jnp.clip(jnp.where(jnp.isfinite(t_fail), t_fail / duration, 0.0), 0.0, 1.0)
        diverged = status != 0
        ok = jnp.isfinite(J) & ~diverged
        cost = jnp.where(ok, jnp.minimum(J, P), P * (2.0 - jnp.where(diverged, frac, 0.0)))
        vals = jnp.where(jnp.isfinite(vals), vals, P)
        return cost, vals

    return jax.jit(jax.vmap(one, in_axes=(None, 0, 0, 0)))


def evaluate_cost(spec: CostSpec, t, signals: Mapping[str, Any], status, t_fail, duration: float):
    """Costs of a batch of runs.

    Parameters
    ----------
    spec
        A cost resolved against the trajectory's signal names (:meth:`CostSpec.resolved`).
    t
        Log times ``(N,)``.
    signals
        ``{name: (B, N)}`` (at least :func:`needed_signals`).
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
    sig = {k: jnp.asarray(signals[k]) for k in needed_signals(spec)}
    t = np.asarray(t, dtype=float)
    log_dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    cost, terms = _compiled(spec, float(duration), log_dt)(jnp.asarray(t), sig, jnp.asarray(status), jnp.asarray(t_fail))
    return np.asarray(cost), np.asarray(terms)

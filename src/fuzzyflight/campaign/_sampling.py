"""Distributions and the design: every run's parameters and noise seed as a pure function of
(campaign seed, run index).

Randomness. Replicate ``r`` of a campaign with seed ``s`` draws

* its noise seed from ``SeedSequence(s, spawn_key=(r,))``;
* the uniform number ``u`` of a random parameter at path ``p`` from
  ``SeedSequence(s, spawn_key=(r, crc32(p)))`` (``sampler = "random"``), or from a Latin hypercube
  of all ``R`` replicates generated once from ``SeedSequence(s, spawn_key=(crc32(p), R))``
  (``sampler = "lhs"``: stratum ``π_p(r)`` of a random permutation ``π_p``, jittered inside it);

and maps ``u`` through the inverse CDF of the parameter's distribution. So a run's values do not
depend on the chunk it is simulated in, the backend, the number of workers, nor on which other
parameters the campaign has; every controller and every grid point sees the same draws and noise
for the same replicate (common random numbers: paired comparisons).

Grid parameters form a full factorial design (in the order of the spec), indexed by the grid
point ``g``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import zlib

import numpy as np
from scipy import special

from ..core.errors import ConfigError
from ._spec import ParamSpec, finite

#: Largest |z| the inverse normal CDF returns for a float64 uniform in (0, 1).
_Z_MAX = 8.5


@dataclasses.dataclass(frozen=True)
class Distribution:
    """A validated distribution of one parameter: ``ppf(u)`` for random ones, ``values`` for grids."""

    path: str
    kind: str
    low: float = math.nan
    high: float = math.nan
    mean: float = math.nan
    std: float = math.nan
    values: tuple[float, ...] = ()

    @property
    def is_grid(self) -> bool:
        return self.kind == "grid"

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Inverse CDF at ``u`` in (0, 1)."""
        u = np.asarray(u, dtype=float)
        if self.kind == "uniform":
            return self.low + (self.high - self.low) * u
        if self.kind == "loguniform":
            return np.exp(math.log(self.low) + (math.log(self.high) - math.log(self.low)) * u)
        if self.kind == "choice":
            k = np.minimum((u * len(self.values)).astype(int), len(self.values) - 1)
            return np.asarray(self.values)[k]
        # normal, truncated to [low, high] (±inf allowed)
        a = special.ndtr((self.low - self.mean) / self.std) if finite(self.low) else 0.0
        b = special.ndtr((self.high - self.mean) / self.std) if finite(self.high) else 1.0
        z = special.ndtri(a + (b - a) * u)
        return np.clip(self.mean + self.std * z, self.low, self.high)

    def support(self) -> tuple[float, float]:
        """Smallest and largest value a draw can take."""
        if self.kind in ("choice", "grid"):
            return min(self.values), max(self.values)
        if self.kind == "normal":
            lo = self.low if finite(self.low) else self.mean - _Z_MAX * self.std
            hi = self.high if finite(self.high) else self.mean + _Z_MAX * self.std
            return lo, hi
        return self.low, self.high


def make_distribution(
    path: str, p: ParamSpec, base: float, bounds: tuple[float, float], unit: str, *, source: str | None
) -> Distribution:
    """Check ``p`` against the parameter's base value and declared range and resolve it.

    Raises
    ------
    ConfigError
        For missing or contradictory fields, impossible bounds, or values outside the declared range.
    """
    key = f"params.{path}"

    def err(msg: str) -> ConfigError:
        return ConfigError(msg, source=source, key=key)

    given = {k for k in ("low", "high", "rel", "mean", "std", "values", "n") if getattr(p, k) is not None}
    forms = {
        "uniform": [{"low", "high"}, {"rel"}],
        "loguniform": [{"low", "high"}],
        "normal": [{"std"}, {"std", "mean", "low", "high"}],
        "choice": [{"values"}],
        "grid": [{"values"}, {"low", "high", "n"}],
    }[p.dist]
    ok = ("std" in given and given <= forms[1]) if p.dist == "normal" else given in forms
    if not ok:
        need = (
            "std and optionally mean, low, high"
            if p.dist == "normal"
            else " or ".join("{" + ", ".join(sorted(a)) + "}" for a in forms)
        )
        raise err(f"{p.dist!r} needs {need}, got {{{', '.join(sorted(given))}}}")
    if p.scale == "log" and not (p.dist == "grid" and p.values is None):
        raise err("scale = 'log' applies to a grid given by low/high/n only")
    for k in ("low", "high", "mean"):
        v = getattr(p, k)
        if v is not None and math.isnan(v):
            raise err(f"{k} must be a number, got NaN")
    if p.values is not None and any(not math.isfinite(v) for v in p.values):
        raise err("values must be finite numbers")
    if p.rel is not None:
        if not math.isfinite(p.rel):
            raise err("rel must be finite")
        lo, hi = sorted((base * (1 - p.rel), base * (1 + p.rel)))
        if base == 0 or p.rel == 0:
            raise err(
                f"rel = {p.rel} about the base value {base} {unit} gives an empty interval; give low/high instead"
            )
        d = Distribution(path, "uniform", low=lo, high=hi)
    elif p.dist in ("uniform", "loguniform"):
        if not (finite(p.low) and finite(p.high) and p.low < p.high):
            raise err(f"{p.dist} needs finite low < high, got [{p.low}, {p.high}]")
        if p.dist == "loguniform" and p.low <= 0:
            raise err(f"loguniform needs low > 0, got {p.low}")
        d = Distribution(path, p.dist, low=p.low, high=p.high)
    elif p.dist == "normal":
        mean = base if p.mean is None else p.mean
        lo = -math.inf if p.low is None else p.low
        hi = math.inf if p.high is None else p.high
        if not lo < hi:
            raise err(f"normal truncation needs low < high, got [{lo}, {hi}]")
        d = Distribution(path, "normal", low=lo, high=hi, mean=mean, std=p.std)
    elif p.dist == "choice":
        d = Distribution(path, "choice", values=tuple(p.values))
    else:
        if p.values is not None:
            vals = tuple(p.values)
        else:
            if not (finite(p.low) and finite(p.high) and p.low < p.high) and not (p.n == 1 and p.low == p.high):
                raise err(f"grid needs finite low < high, got [{p.low}, {p.high}]")
            if p.scale == "log" and p.low <= 0:
                raise err(f"a log grid needs low > 0, got {p.low}")
            pts = np.geomspace(p.low, p.high, p.n) if p.scale == "log" else np.linspace(p.low, p.high, p.n)
            vals = tuple(float(v) for v in pts)
        if len(set(vals)) != len(vals):
            raise err("grid values must be distinct")
        d = Distribution(path, "grid", values=vals)
    lo, hi = d.support()
    blo, bhi = bounds
    if lo < blo or hi > bhi:
        what = (
            "normal(mean, std) reaches"
            if d.kind == "normal" and not (finite(d.low) and finite(d.high))
            else "draws reach"
        )
        fix = "; truncate it with low/high" if d.kind == "normal" else ""
        raise err(f"{what} [{lo:.6g}, {hi:.6g}], outside the declared range [{blo:g}, {bhi:g}] {unit}{fix}")
    return d


def _crc(path: str) -> int:
    return zlib.crc32(path.encode())


def noise_seed(seed: int, replicate: int) -> int:
    """The noise seed of replicate ``r`` (a 31-bit integer)."""
    return int(np.random.SeedSequence(seed, spawn_key=(replicate,)).generate_state(1, np.uint32)[0] >> 1)


def uniforms(seed: int, path: str, replicates: np.ndarray, n_replicates: int, sampler: str) -> np.ndarray:
    """The uniform numbers in (0, 1) of parameter ``path`` for the given replicates."""
    replicates = np.asarray(replicates, dtype=np.int64)
    if sampler == "lhs":
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_crc(path), n_replicates)))
        strata = rng.permutation(n_replicates)
        jitter = rng.random(n_replicates)
        u = (strata + jitter) / n_replicates
        return np.clip(u[replicates], 1e-300, 1 - 2.0**-53)
    out = np.empty(len(replicates))
    for i, r in enumerate(replicates):
        out[i] = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(int(r), _crc(path)))).random()
    return np.clip(out, 1e-300, 1 - 2.0**-53)


@dataclasses.dataclass(frozen=True)
class Design:
    """Grid points × replicates; run ``i`` of a case is grid point ``i // R``, replicate ``i % R``."""

    seed: int
    n_replicates: int
    sampler: str
    random: tuple[Distribution, ...]
    grid: tuple[Distribution, ...]

    @property
    def n_grid(self) -> int:
        return math.prod(len(d.values) for d in self.grid)

    @property
    def per_case(self) -> int:
        return self.n_grid * self.n_replicates

    def grid_points(self) -> list[tuple[float, ...]]:
        return list(itertools.product(*(d.values for d in self.grid)))

    def values(self, local: np.ndarray) -> dict[str, np.ndarray]:
        """Parameter values ``{path: (n,)}`` of the runs with in-case indices ``local``."""
        local = np.asarray(local, dtype=np.int64)
        g, r = np.divmod(local, self.n_replicates)
        out: dict[str, np.ndarray] = {}
        if self.grid:
            pts = np.asarray(self.grid_points(), dtype=float)
            for j, d in enumerate(self.grid):
                out[d.path] = pts[g, j]
        for d in self.random:
            out[d.path] = d.ppf(uniforms(self.seed, d.path, r, self.n_replicates, self.sampler))
        return out

    def seeds(self, local: np.ndarray) -> np.ndarray:
        """Noise seeds of the runs with in-case indices ``local``."""
        r = np.asarray(local, dtype=np.int64) % self.n_replicates
        return np.asarray([noise_seed(self.seed, int(x)) for x in r], dtype=np.int64)

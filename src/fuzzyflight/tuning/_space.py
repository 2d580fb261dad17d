"""The search space of a controller: its tunable gains flattened to a vector, scaled to a unit box.

Every declared gain with ``tunable=True`` (see :func:`fuzzyflight.core.params.param`) is searched
inside its ``tune_bounds`` (or its finite admissible ``bounds``) on its declared scale. Array
gains contribute one coordinate per element, named ``K[0,1]`` (row-major). Optimisers see the
unit box ``[0, 1]^n``; :meth:`SearchSpace.decode` maps back and clips, so a decoded gain is
always inside its bounds.

A bounds file (TOML) overrides the defaults::

    only = ["kp", "kd"]              # optional: tune only these gains
    exclude = ["u0"]                 # optional: never tune these
    [bounds]
    kp = [0.5, 200.0]                # short form: [lo, hi], scale as declared
    kd = { lo = 0.05, hi = 50.0, scale = "log" }
    "K[0,1]" = [0.0, 20.0]           # one element of an array gain

Naming a declared but non-tunable gain under ``[bounds]`` makes it tunable.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..core import tomlio as _toml
from ..core.controller import Controller
from ..core.errors import ConfigError

_SCALES = ("linear", "log")


@dataclasses.dataclass(frozen=True)
class Dim:
    """One coordinate of the search space."""

    name: str  #: ``gain`` or ``gain[i,j]``
    gain: str  #: the controller field
    index: tuple[int, ...]  #: element of the gain (``()`` for a scalar)
    lo: float
    hi: float
    scale: str  #: ``"linear"`` or ``"log"``

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        if self.scale == "log":
            return (np.log(x) - math.log(self.lo)) / (math.log(self.hi) - math.log(self.lo))
        return (x - self.lo) / (self.hi - self.lo)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        u = np.clip(u, 0.0, 1.0)
        if self.scale == "log":
            x = np.exp(math.log(self.lo) + u * (math.log(self.hi) - math.log(self.lo)))
        else:
            x = self.lo + u * (self.hi - self.lo)
        return np.clip(x, self.lo, self.hi)


def _element_name(gain: str, idx: tuple[int, ...]) -> str:
    return gain if not idx else f"{gain}[{','.join(str(i) for i in idx)}]"


@dataclasses.dataclass(frozen=True)
class SearchSpace:
    """Tunable coordinates of one controller, with the controller they apply to.

    Attributes
    ----------
    controller
        The base controller (its non-tuned gains and structure are kept).
    dims
        The coordinates, in declaration order of the gains.
    """

    controller: Controller
    dims: tuple[Dim, ...]

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_controller(
        cls,
        controller: Controller,
        overrides: Mapping[str, Any] | str | Path | None = None,
        *,
        source: str | None = None,
    ) -> "SearchSpace":
        """The space of ``controller``'s tunable gains, with optional overrides.

        Parameters
        ----------
        controller
            A built controller (array gains have their final shapes).
        overrides
            A bounds file path, or its parsed content (see the module docstring).

        Raises
        ------
        ConfigError
            Unknown gain or key, ``lo >= hi``, non-positive log bounds, bounds outside the
            gain's admissible range, or a tunable gain without finite bounds.
        """
        if isinstance(overrides, (str, Path)):
            overrides, source = read_bounds_file(overrides), str(overrides)
        spec = dict(overrides or {})
        src = source or "<bounds>"
        info = controller.parameters()
        cname = controller.name

        def err(msg: str, key: str | None = None) -> ConfigError:
            return ConfigError(msg, source=src, key=key)

        extra = set(spec) - {"only", "exclude", "bounds"}
        if extra:
            k = sorted(extra)[0]
            raise err("unknown key (expected 'only', 'exclude' and a [bounds] table)", k)
        names: dict[str, list[str]] = {}
        for key in ("only", "exclude"):
            v = spec.get(key, [])
            if not isinstance(v, list) or not all(isinstance(s, str) for s in v):
                raise err("expected a list of gain names", key)
            for s in v:
                if s not in info:
                    raise err(f"unknown parameter {s!r} for controller {cname!r}; known: {', '.join(info)}", key)
            names[key] = v
        bounds = spec.get("bounds", {})
        if not isinstance(bounds, dict):
            raise err("expected a table of name = [lo, hi] or {lo, hi, scale}", "bounds")

        # element overrides: "gain" or "gain[i,j]"
        parsed: dict[str, tuple[str, tuple[int, ...] | None, float, float, str | None]] = {}
        for key, val in bounds.items():
            gain, idx = _parse_name(key)
            if gain not in info:
                raise err(
                    f"unknown parameter {gain!r} for controller {cname!r}; known: {', '.join(info)}", f"bounds.{key}"
                )
            scale = None
            if isinstance(val, dict):
                bad = set(val) - {"lo", "hi", "scale"}
                if bad:
                    raise err("unknown key (expected lo, hi, scale)", f"bounds.{key}.{sorted(bad)[0]}")
                if "lo" not in val or "hi" not in val:
                    raise err("needs both lo and hi", f"bounds.{key}")
                lo, hi, scale = val["lo"], val["hi"], val.get("scale")
            elif isinstance(val, list) and len(val) == 2:
                lo, hi = val
            else:
                raise err(f"expected [lo, hi] or {{lo, hi, scale}}, got {val!r}", f"bounds.{key}")
            for v in (lo, hi):
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise err(f"bounds must be finite numbers, got {val!r}", f"bounds.{key}")
            if scale is not None and scale not in _SCALES:
                raise err(f"scale must be 'linear' or 'log', got {scale!r}", f"bounds.{key}.scale")
            if not lo < hi:
                raise err(f"needs lo < hi, got [{lo}, {hi}]", f"bounds.{key}")
            plo, phi = info[gain].bounds
            if lo < plo or hi > phi:
                raise err(f"[{lo}, {hi}] leaves the admissible range [{plo}, {phi}] of {gain}", f"bounds.{key}")
            parsed[gain if idx is None else _element_name(gain, idx)] = (gain, idx, float(lo), float(hi), scale)

        for key, (gain, idx, *_rest) in parsed.items():
            if idx is not None:
                shape = np.asarray(getattr(controller, gain)).shape
                if len(idx) != len(shape) or any(i >= s for i, s in zip(idx, shape)):
                    raise err(f"{key} is not an element of {gain} (shape {shape})", f"bounds.{key}")
        overridden = {g for g, _, _, _, _ in parsed.values()}
        dims: list[Dim] = []
        for gain, p in info.items():
            tunable = (p.tunable or gain in overridden) and gain not in names["exclude"]
            if names["only"]:
                tunable = gain in names["only"]
            if not tunable:
                continue
            value = np.asarray(getattr(controller, gain), dtype=float)
            whole = parsed.get(gain)
            for idx in np.ndindex(value.shape) if value.ndim else [()]:
                ename = _element_name(gain, idx)
                ov = parsed.get(ename) if idx else None
                ov = ov or whole
                if ov is not None:
                    lo, hi, scale = ov[2], ov[3], ov[4] or p.scale
                else:
                    lo, hi = p.tune_bounds if p.tune_bounds is not None else p.bounds
                    scale = p.scale
                    if not (math.isfinite(lo) and math.isfinite(hi)):
                        raise err(
                            f"tunable gain {gain!r} of {cname!r} has no finite tune_bounds; give them under [bounds]",
                            f"bounds.{gain}",
                        )
                if scale == "log" and lo <= 0:
                    raise err(f"log scale needs lo > 0, got lo = {lo} for {ename}", f"bounds.{ename}")
                dims.append(Dim(ename, gain, tuple(int(i) for i in idx), float(lo), float(hi), scale))
        if not dims:
            raise err(f"controller {cname!r} has nothing to tune (no tunable gains selected)")
        return cls(controller=controller, dims=tuple(dims))

    # -- mapping --------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.dims)

    @property
    def names(self) -> list[str]:
        return [d.name for d in self.dims]

    @property
    def lower(self) -> np.ndarray:
        return np.array([d.lo for d in self.dims])

    @property
    def upper(self) -> np.ndarray:
        return np.array([d.hi for d in self.dims])

    def to_physical(self, U: np.ndarray) -> np.ndarray:
        """Unit-box points ``(..., n)`` to gain values (clipped into the bounds)."""
        U = np.asarray(U, dtype=float)
        return np.stack([d.from_unit(U[..., i]) for i, d in enumerate(self.dims)], axis=-1)

    def to_unit(self, X: np.ndarray) -> np.ndarray:
        """Gain values ``(..., n)`` to the unit box (values outside the bounds are clipped)."""
        X = np.clip(np.asarray(X, dtype=float), self.lower, self.upper)
        return np.clip(np.stack([d.to_unit(X[..., i]) for i, d in enumerate(self.dims)], axis=-1), 0.0, 1.0)

    def initial(self) -> np.ndarray:
        """The base controller's gains as a unit-box point (clipped into the bounds)."""
        x = np.array([float(np.asarray(getattr(self.controller, d.gain))[d.index]) for d in self.dims])
        return self.to_unit(x)

    def gains(self, u: np.ndarray) -> dict[str, Any]:
        """``{gain: value}`` (scalars as float, arrays as nested lists) for one unit-box point."""
        x = self.to_physical(np.asarray(u, dtype=float))
        out: dict[str, np.ndarray] = {}
        for d, v in zip(self.dims, x):
            if d.gain not in out:
                out[d.gain] = np.array(np.asarray(getattr(self.controller, d.gain), dtype=float))
            base = float(out[d.gain][d.index]) if d.index else float(out[d.gain])
            if abs(v - base) <= 1e-12 * max(abs(base), 1e-300):
                v = base  # an untouched coordinate keeps its exact configured value (log round trip)
            if d.index:
                out[d.gain][d.index] = v
            else:
                out[d.gain] = np.asarray(v)
        return {k: (float(v) if v.ndim == 0 else v.tolist()) for k, v in out.items()}

    def apply(self, u: np.ndarray, controller: Controller | None = None) -> Controller:
        """The controller (default: the base one) with the gains of unit-box point ``u``."""
        return (controller or self.controller).with_gains(**self.gains(u))

    def describe(self) -> list[dict[str, Any]]:
        """One row per coordinate: name, bounds, scale, initial value."""
        x0 = self.to_physical(self.initial())
        return [dict(name=d.name, lo=d.lo, hi=d.hi, scale=d.scale, initial=float(v)) for d, v in zip(self.dims, x0)]


def _parse_name(key: str) -> tuple[str, tuple[int, ...] | None]:
    if "[" not in key:
        return key, None
    gain, _, rest = key.partition("[")
    if not rest.endswith("]"):
        raise ConfigError(f"bad element name {key!r} (expected gain[i] or gain[i,j])", key=f"bounds.{key}")
    try:
        idx = tuple(int(s) for s in rest[:-1].split(","))
    except ValueError:
        raise ConfigError(f"bad element name {key!r} (expected gain[i] or gain[i,j])", key=f"bounds.{key}") from None
    return gain, idx


def read_bounds_file(path: str | Path) -> dict[str, Any]:
    """Parse a bounds file (TOML); syntax errors become :class:`ConfigError` naming the file."""
    return _toml.read(path, "bounds file")

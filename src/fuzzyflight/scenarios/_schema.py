"""Scenario files: TOML validated into typed objects.

Every error names the file, the dotted key and what was expected.
"""

from __future__ import annotations

import difflib
import math
from typing import Annotated, Any, Literal, get_args, get_origin

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializeAsAny,
    ValidationError,
    WrapValidator,
    field_validator,
    model_validator,
)

from ..core.metrics import MetricOptions
from ..core.signals import WAVEFORM_KINDS


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class TimeSpec(_Model):
    """Time grid. ``control_period`` must be a multiple of ``dt``, ``log_period`` of ``control_period``
    and ``duration`` of ``log_period`` (so the run simulates exactly ``duration``)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    duration: float = Field(gt=0, description="simulated time [s]")
    dt: float = Field(gt=0, description="integration step [s]")
    control_period: float | None = Field(default=None, gt=0, description="controller period [s] (default dt)")
    log_period: float | None = Field(default=None, gt=0, description="logging period [s] (default control period)")
    integrator: Literal["rk4", "euler"] = "rk4"
    unroll: int = Field(
        default=1,
        ge=1,
        le=64,
        description="unroll factor of the control-period loop (speed "
        "knob: 1 compiles fastest and was fastest on CPU in benchmarks/sim_core.py)",
    )


class PlantSpec(_Model):
    """Plant, preset and parameters.

    ``params`` define the vehicle (nominal *and* true); ``true_params`` (absolute) and
    ``true_scale`` (multiplicative) change only the simulated plant, never what the
    controllers know: model mismatch.
    """

    name: str
    preset: str | None = None
    params: dict[str, float | list[float]] = {}
    true_params: dict[str, float | list[float]] = {}
    true_scale: dict[str, float] = {}


class TermSpec(_Model):
    """One waveform term (see :class:`fuzzyflight.core.signals.Waveform`); every number finite."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    kind: str
    value: float | None = None
    amplitude: float | None = None
    slope: float | None = None
    t0: float | None = None
    t1: float | None = None
    frequency: float | None = Field(default=None, ge=0, description="[Hz]")
    phase: float | None = None

    @field_validator("kind")
    @classmethod
    def _kind(cls, v: str) -> str:
        if v not in WAVEFORM_KINDS:
            raise ValueError(f"unknown waveform kind {v!r}; expected one of {', '.join(WAVEFORM_KINDS)}")
        return v

    def as_dict(self) -> dict[str, Any]:
        return {k: v for k, v in self.model_dump().items() if v is not None}


class DisturbanceSpec(TermSpec):
    """An additive waveform on ``channel``: ``dynamics.<d>``, ``input.<u>`` or ``output.<y>``."""

    channel: str


class EventSpec(_Model):
    """At time ``t`` [s], set, add to, or scale a plant parameter (exactly one of the three; finite)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    t: float = Field(ge=0)
    param: str
    set: float | None = None
    add: float | None = None
    scale: float | None = None

    @model_validator(mode="after")
    def _one_op(self) -> "EventSpec":
        given = [k for k in ("set", "add", "scale") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"an event needs exactly one of set/add/scale, got {given or 'none'}")
        return self

    @property
    def op(self) -> str:
        return next(k for k in ("set", "add", "scale") if getattr(self, k) is not None)

    @property
    def value(self) -> float:
        return float(getattr(self, self.op))


def _metric_entry(value: Any, handler: Any) -> Any:
    from ..core.metrics import validate_entry

    return validate_entry(value)


#: One ``[[metrics]]`` entry: a discriminated union on ``kind`` over the options models of the
#: metric kinds registered when the file is read (core and plugins), see :mod:`fuzzyflight.core.metrics`.
MetricSpec = Annotated[SerializeAsAny[MetricOptions], WrapValidator(_metric_entry)]


class ScenarioSpec(_Model):
    """A whole scenario file."""

    name: str
    description: str = ""
    time: TimeSpec
    plant: PlantSpec
    controllers: list[str] = Field(min_length=1, description="controllers run by default")
    controller: dict[str, dict[str, Any]] = Field(default_factory=dict, description="per-controller configuration")
    reference: dict[str, Any] = Field(default_factory=lambda: {"kind": "setpoint"})
    initial_state: dict[str, float] = {}
    bounds: dict[str, tuple[float, float]] = {}
    events: list[EventSpec] = []
    disturbances: list[DisturbanceSpec] = []
    noise: dict[str, float] = Field(default_factory=dict, description="measurement noise std per output")
    metrics: list[MetricSpec] = []
    seed: int = Field(default=0, ge=0, lt=2**63, description="noise seed")

    @field_validator("noise")
    @classmethod
    def _noise(cls, v: dict[str, float]) -> dict[str, float]:
        for k, s in v.items():
            if not (s >= 0 and math.isfinite(s)):
                raise ValueError(f"noise std for {k!r} must be a finite number >= 0, got {s}")
        return v

    @field_validator("initial_state")
    @classmethod
    def _initial(cls, v: dict[str, float]) -> dict[str, float]:
        for k, x in v.items():
            if not math.isfinite(x):
                raise ValueError(f"initial {k!r} must be a finite number, got {x}")
        return v

    @field_validator("bounds")
    @classmethod
    def _bounds(cls, v: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
        for k, (lo, hi) in v.items():
            if not lo < hi:
                raise ValueError(f"bounds for {k!r} need lower < upper, got [{lo}, {hi}]")
        return v


def _models(tp: Any) -> list[type[BaseModel]]:
    """The model classes an annotation may hold (``X``, ``X | None``, ``Annotated[A | B, ...]``)."""
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    if get_origin(tp) in (list, tuple, dict):
        return []
    return [m for arg in get_args(tp) for m in _models(arg)]


def _step(tp: Any, part: Any) -> Any:
    """The annotation found at ``part`` (a key or an index) inside annotation ``tp``."""
    if get_origin(tp) in (list, tuple) and isinstance(part, int):
        return get_args(tp)[0] if get_args(tp) else None
    if get_origin(tp) is dict:
        return get_args(tp)[1] if get_args(tp) else None
    for m in _models(tp):
        if part in m.model_fields:
            return m.model_fields[part].annotation
    for m in _models(tp):  # a tagged union puts the tag in the location
        if any(get_origin(f.annotation) is Literal and part in get_args(f.annotation) for f in m.model_fields.values()):
            return m
    if get_origin(tp) is not None and not _models(tp):
        for arg in get_args(tp):  # Optional[list[...]] and friends
            found = _step(arg, part)
            if found is not None:
                return found
    return None


def _accepted_at(model: type[BaseModel], loc: tuple) -> list[str]:
    """The keys accepted by the table at ``loc`` (empty when unknown)."""
    tp: Any = model
    for part in loc:
        tp = _step(tp, part)
        if tp is None:
            return []
    ms = _models(tp)
    return list(ms[0].model_fields) if len(ms) == 1 else []


def problems(err: ValidationError, model: type[BaseModel] | None = None) -> list[tuple[str, str]]:
    """Every problem of a pydantic error as ``(dotted key, message)``, unknown keys first.

    An unknown key gets a did-you-mean among the keys accepted at its place (when ``model``,
    the validated class, is given).
    """
    out: list[tuple[int, str, str]] = []
    for e in err.errors():
        loc = tuple(e["loc"])
        key = ".".join(str(p) for p in loc)
        msg = e["msg"].removeprefix("Value error, ")
        rank = 1
        if e["type"] == "extra_forbidden":
            rank, msg = 0, "unknown key"
            known = _accepted_at(model, loc[:-1]) if model is not None else []
            if known:
                close = difflib.get_close_matches(str(loc[-1]), known, n=1, cutoff=0.6)
                msg += f" (did you mean {close[0]!r}?)" if close else f"; accepted: {', '.join(known)}"
        elif e["type"] == "missing":
            msg = "required key is missing"
        elif "input" in e and e["type"] != "value_error":
            msg = f"{msg} (got {e['input']!r})"
        out.append((rank, key, msg))
    out.sort(key=lambda r: r[0])  # stable: unknown keys first, then file order
    return [(k, m) for _, k, m in out]


def format_validation_error(err: ValidationError, model: type[BaseModel] | None = None) -> tuple[str | None, str]:
    """A pydantic error as ``(key, message)`` for :class:`~fuzzyflight.core.errors.ConfigError`.

    One problem: its dotted key and message. Several: no single key, and a message listing
    every problem on its own line (unknown keys first, see :func:`problems`).
    """
    found = problems(err, model)
    if len(found) == 1:
        return found[0]
    lines = "".join(f"\n  {k}: {m}" if k else f"\n  {m}" for k, m in found)
    return None, f"{len(found)} problems:{lines}"

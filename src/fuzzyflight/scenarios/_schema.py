"""Scenario files: TOML validated into typed objects.

Every error names the file, the dotted key and what was expected.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import (BaseModel, ConfigDict, Field, SerializeAsAny, ValidationError, WrapValidator, field_validator,
                      model_validator)

from ..metrics import MetricOptions
from ..signals import WAVEFORM_KINDS


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class TimeSpec(_Model):
    """Time grid. ``control_period`` must be a multiple of ``dt``, ``log_period`` of ``control_period``."""

    duration: float = Field(gt=0, description="simulated time [s]")
    dt: float = Field(gt=0, description="integration step [s]")
    control_period: float | None = Field(default=None, gt=0, description="controller period [s] (default dt)")
    log_period: float | None = Field(default=None, gt=0, description="logging period [s] (default control period)")
    integrator: Literal["rk4", "euler"] = "rk4"
    unroll: int = Field(default=1, ge=1, le=64, description="unroll factor of the control-period loop (speed "
                        "knob: 1 compiles fastest and was fastest on CPU in benchmarks/sim_core.py)")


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
    """One waveform term (see :class:`fuzzyflight.signals.Waveform`)."""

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
    """At time ``t`` [s], set, add to, or scale a plant parameter (exactly one of the three)."""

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
    from ..metrics import validate_entry

    return validate_entry(value)


#: One ``[[metrics]]`` entry: a discriminated union on ``kind`` over the options models of the
#: metric kinds registered when the file is read (core and plugins), see :mod:`fuzzyflight.metrics`.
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
    seed: int = 0

    @field_validator("noise")
    @classmethod
    def _noise(cls, v: dict[str, float]) -> dict[str, float]:
        for k, s in v.items():
            if not (s >= 0 and math.isfinite(s)):
                raise ValueError(f"noise std for {k!r} must be a finite number >= 0, got {s}")
        return v

    @field_validator("bounds")
    @classmethod
    def _bounds(cls, v: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
        for k, (lo, hi) in v.items():
            if not lo < hi:
                raise ValueError(f"bounds for {k!r} need lower < upper, got [{lo}, {hi}]")
        return v


def format_validation_error(err: ValidationError) -> tuple[str, str]:
    """First problem of a pydantic error as (dotted key, message)."""
    e = err.errors()[0]
    key = ".".join(str(p) for p in e["loc"])
    msg = e["msg"]
    if e["type"] == "extra_forbidden":
        msg = "unknown key"
    elif e["type"] == "missing":
        msg = "required key is missing"
    elif "input" in e and e["type"] not in ("value_error",):
        msg = f"{msg} (got {e['input']!r})"
    more = len(err.errors()) - 1
    if more:
        msg += f" (and {more} more problem{'s' if more > 1 else ''})"
    return key, msg.removeprefix("Value error, ")

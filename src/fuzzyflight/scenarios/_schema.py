"""Scenario files: TOML validated into typed objects.

Every error names the file, the dotted key and what was expected.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    SerializeAsAny,
    WrapValidator,
    field_validator,
    model_validator,
)

from ..core.config import TermSpec
from ..core.metrics import MetricOptions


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

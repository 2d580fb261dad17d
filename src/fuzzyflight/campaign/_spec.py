"""Campaign specifications: TOML or Python dictionaries validated into typed objects.

A campaign names scenarios, controllers, a number of Monte Carlo replicates, a seed, and
distributions on parameters addressed by dotted paths (see ``docs/campaigns.md``)::

    name = "payload-mismatch"
    scenarios = ["quadrotor-payload"]
    controllers = ["smc", "afflc"]
    runs = 200                 # replicates per (scenario, controller, grid point)
    seed = 0
    sampler = "random"         # or "lhs" (Latin hypercube over the replicates)

    [params."plant.Ixx"]
    dist = "uniform"
    rel = 0.2                  # ±20 % about the true plant's value

Every path, bound and name is checked against the declared parameters (units, ranges) of the
plants and controllers before anything is compiled.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import re
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..core import tomlio as _toml
from ..core.config import format_validation_error
from ..core.errors import ConfigError

__all__ = ["CampaignSpec", "ParamSpec", "ReportSpec", "load_spec", "spec_from_dict"]

DISTRIBUTIONS = ("uniform", "normal", "loguniform", "choice", "grid")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ParamSpec(_Model):
    """A distribution on one parameter.

    ``uniform``: ``low``/``high``, or ``rel`` (±fraction about the base value).
    ``normal``: ``std`` and ``mean`` (default: the base value); optional truncation ``low``/``high``.
    ``loguniform``: ``low``/``high`` > 0.
    ``choice``: ``values`` (equally likely).
    ``grid``: ``values``, or ``low``/``high``/``n`` (+ ``scale = "log"``): every value is run.
    """

    dist: Literal["uniform", "normal", "loguniform", "choice", "grid"]
    low: float | None = None
    high: float | None = None
    rel: float | None = Field(default=None, ge=0, description="±fraction about the base value (uniform)")
    mean: float | None = None
    std: float | None = Field(default=None, gt=0)
    values: list[float] | None = Field(default=None, min_length=1)
    n: int | None = Field(default=None, ge=1, description="grid points between low and high")
    scale: Literal["linear", "log"] = "linear"


class ReportSpec(_Model):
    """What ``fuzzyflight campaign report`` plots: the accuracy and effort metrics of the scatter
    (default: the first metric, and the first whose name contains ``energy``), the CVaR level."""

    accuracy: str | None = None
    effort: str | None = None
    cvar_level: float = Field(default=0.95, gt=0, lt=1)


class CampaignSpec(_Model):
    """A whole campaign file."""

    name: str
    description: str = ""
    scenarios: list[str] = Field(min_length=1, description="built-in scenario names or TOML paths")
    controllers: list[str] | None = Field(default=None, description="default: each scenario's list")
    runs: int = Field(description="Monte Carlo replicates per scenario × controller × grid point")
    seed: int = Field(default=0, ge=0)
    sampler: Literal["random", "lhs"] = "random"
    chunk_size: int | None = Field(
        default=None,
        ge=1,
        description="runs simulated together in one vmapped batch "
        "(default: 256 per host device, fewer where their logs would exceed 1 GiB)",
    )
    params: dict[str, ParamSpec] = Field(default_factory=dict)
    report: ReportSpec = Field(default_factory=ReportSpec)

    def digest(self) -> str:
        """SHA-256 of everything that determines the results (not ``chunk_size``, which does not)."""
        d = self.model_dump(mode="json", exclude={"chunk_size", "report", "description"})
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()


def spec_from_dict(data: dict[str, Any], *, source: str = "<dict>", base: Path | None = None) -> CampaignSpec:
    """Validate the shape of a campaign given as a (TOML-shaped) dictionary.

    Relative scenario paths are resolved against ``base`` (the spec file's folder). The
    semantic checks (paths, bounds) happen in :func:`fuzzyflight.campaign.Campaign.build`.
    """
    try:
        spec = CampaignSpec.model_validate(data)
    except ValidationError as e:
        key, msg = format_validation_error(e)
        raise ConfigError(msg, source=source, key=key) from None
    if spec.runs < 1:
        raise ConfigError(f"runs must be >= 1 (a campaign of {spec.runs} runs does nothing)", source=source, key="runs")
    if base is not None:
        scen = [str(base / s) if s.endswith(".toml") and not Path(s).is_absolute() else s for s in spec.scenarios]
        spec = spec.model_copy(update={"scenarios": scen})
    return spec


def load_spec(path: str | Path) -> CampaignSpec:
    """Read a campaign TOML file (shape only; see :func:`spec_from_dict`)."""
    path = Path(path)
    data = _toml.read(path, "campaign file")
    return spec_from_dict(data, source=str(path), base=path.parent)


# -- dotted paths ------------------------------------------------------------------------
_ELEMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+(?:\s*,\s*\d+)*)\])?$")


def split_element(name: str, *, source: str | None, key: str) -> tuple[str, tuple[int, ...] | None]:
    """``"K[0,1]"`` -> ``("K", (0, 1))``; ``"m"`` -> ``("m", None)``."""
    m = _ELEMENT.match(name)
    if m is None:
        raise ConfigError(
            f"bad parameter name {name!r} (expected name or name[i] or name[i,j])", source=source, key=key
        )
    idx = None if m.group(2) is None else tuple(int(i) for i in m.group(2).split(","))
    return m.group(1), idx


def unknown_path(path: str, known: list[str], *, source: str | None) -> ConfigError:
    """An error for an unknown dotted path, with the closest known paths."""
    close = difflib.get_close_matches(path, known, n=3, cutoff=0.6)
    hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    return ConfigError(
        f"unknown parameter path {path!r}{hint} (paths are plant.<param>, "
        f"controller.<name>.<gain>, scenario.noise.<output>, scenario.initial_state.<state>, "
        f"scenario.events.<i>.value)",
        source=source,
        key=f"params.{path}",
    )


def finite(v: float | None) -> bool:
    return v is not None and math.isfinite(v)

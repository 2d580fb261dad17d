"""The result of a scenario run for several controllers (:class:`RunResult`): trajectories,
metrics, and the tables a report shows from them."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd

from ..core.controller import Controller
from ..core.trajectory import Trajectory
from ..scenarios import Scenario


@dataclasses.dataclass
class RunResult:
    """Trajectories and metrics of one scenario run for several controllers."""

    scenario: Scenario
    seed: int
    trajectories: dict[str, Trajectory]
    metrics: pd.DataFrame
    tables: dict[str, pd.DataFrame] = dataclasses.field(default_factory=dict)
    #: the controllers as run (scenario configuration and ``gains`` applied)
    controllers: dict[str, Controller] = dataclasses.field(default_factory=dict)
    #: every simulated noise seed (``seed`` first)
    seeds: list[int] = dataclasses.field(default_factory=list)
    #: metrics of every seed: columns ``controller, seed, metric, value, unit``
    seed_metrics: pd.DataFrame | None = None
    #: the gains file the ``gains`` came from, if any
    gains_source: str | None = None
    #: wall-clock seconds of each phase (tracing, compiling and simulating, drawing, ...)
    timings: dict[str, float] = dataclasses.field(default_factory=dict)

    def failures(self) -> list[tuple[str, int, str, float]]:
        """Every run that did not complete, ``(controller, seed, status, t_fail)``, in run order
        (the noise seeds' runs included)."""
        sm = self.seed_metrics
        out = []
        if sm is not None and not sm.empty:
            first = sm.drop_duplicates(["controller", "seed"])
            for r in first.itertuples():
                if r.status != "completed":
                    out.append((r.controller, int(r.seed), r.status, float(r.t_fail)))
        for n, tr in self.trajectories.items():  # no seed metrics (no metrics declared): the runs themselves
            if not tr.completed and not any(f[0] == n and f[1] == self.seed for f in out):
                out.insert(0, (n, self.seed, tr.status.name, tr.t_fail))
        return out

    def failure_text(self, controller: str) -> str | None:
        """``"failed at t = … s"`` for a controller whose main run failed, else ``None``."""
        tr = self.trajectories[controller]
        return None if tr.completed else f"failed at t = {tr.t_fail:.3f} s ({tr.status.name})"

    def mark_failures(self, df: pd.DataFrame) -> pd.DataFrame:
        """``df`` with every empty cell of a column named after a controller whose main run failed
        reading ``failed at t = … s``: such a cell is a failed run, not a blank."""
        for c in df.columns:
            text = self.failure_text(c) if c in self.trajectories else None
            if text is None:
                continue
            col = df[c].astype(object)
            blank = [v is None or v == "" or (isinstance(v, float) and math.isnan(v)) for v in col.tolist()]
            df[c] = [text if b else v for b, v in zip(blank, col.tolist())]
        return df

    def gains(self) -> dict[str, dict[str, float | list]]:
        """The declared gains each controller actually ran with (JSON-compatible)."""
        return {n: {k: np.asarray(getattr(c, k)).tolist() for k in c.parameters()} for n, c in self.controllers.items()}

    def metrics_wide(self) -> pd.DataFrame:
        """Metrics as a table: one row per metric (with unit), one column per controller."""
        df = self.metrics
        rows = list(dict.fromkeys(zip(df.metric, df.unit)))  # file order; a failed run's NaN rows kept
        value = dict(zip(zip(df.controller, df.metric, df.unit), df.value))
        wide = pd.DataFrame(rows, columns=["metric", "unit"])
        for c in self.trajectories:
            wide[c] = [value.get((c, m, u), math.nan) for m, u in rows]
        return wide

    def metric_kinds(self) -> dict[str, str]:
        """Metric row name → metric kind (from the scenario's ``[[metrics]]``)."""
        out: dict[str, str] = {}
        for spec in self.scenario.spec.metrics:
            name = spec.name or spec.kind
            if spec.per_signal:
                out.update({f"{name}_{sig.split('.', 1)[-1]}": spec.kind for sig in spec.signals})
            if spec.aggregate is not None:
                out[spec.aggregate_name] = spec.kind
        return out

    def metrics_table(self) -> pd.DataFrame:
        """:meth:`metrics_wide` with notes on the cells that need one (``attrs["notes"]``, see
        :mod:`fuzzyflight.report.tables`): a settling time of 0 means the signal never left the
        band, ∞ that it never settled."""
        wide = self.metrics_wide()
        kinds = self.metric_kinds()
        notes = []
        for i, row in wide.iterrows():
            if kinds.get(row["metric"]) != "settling_time":
                continue
            for c in self.trajectories:
                v = row[c]
                if v == 0:
                    notes.append((i, c, "0: the signal never left the settling band in this window"))
                elif v == math.inf:
                    notes.append((i, c, "∞: the signal did not settle within the band in this window"))
        wide.attrs["notes"] = notes
        return self.mark_failures(wide)

    def gains_table(self) -> pd.DataFrame:
        """Every declared gain of every controller as run: ``controller, gain, value, unit, changed``
        (``changed``: set by the scenario or a gains file instead of the declared default)."""
        rows = []
        for n, c in self.controllers.items():
            for k, info in c.parameters().items():
                v = np.asarray(getattr(c, k))
                default = np.asarray(info.default, dtype=float)
                changed = v.shape != default.shape or not np.allclose(v, default, rtol=1e-12, atol=0.0)
                rows.append(
                    dict(controller=n, gain=k, value=_short_value(v), unit=info.unit, changed="yes" if changed else "")
                )
        return pd.DataFrame(rows, columns=["controller", "gain", "value", "unit", "changed"])

    def value(self, controller: str, metric: str) -> float:
        """One metric value."""
        sel = self.metrics[(self.metrics.controller == controller) & (self.metrics.metric == metric)]
        if sel.empty:
            raise KeyError(f"{controller}/{metric}")
        return float(sel.value.iloc[0])


def _short_value(v: np.ndarray) -> float | str:
    if v.ndim == 0:
        return float(v)
    return "[" + ", ".join(f"{x:.4g}" for x in v.ravel()) + "]"

"""Trajectories: named signals with units, run status, pandas/Parquet/plot.

Signal names are grouped by prefix:

============ =====================================================
prefix       meaning
============ =====================================================
``state.``   plant state ``x`` (true, noise-free)
``meas.``    measured output ``y`` given to the controller
``cmd.``     controller command ``u`` (held for one control period)
``input.``   input applied to the plant (after saturation and input disturbance)
``ref.``     reference signals and derivatives
``tel.``     controller telemetry (adaptive gains, estimates, ...)
``param.``   true value of each plant parameter changed by events
============ =====================================================

``traj["z"]`` resolves a short name by the one rule of
:func:`fuzzyflight.core.run_setup.resolve_signal` (unique name; else the measurement and the reference give
way, so ``"q"`` is ``state.q``; else an error listing the candidates).

A :class:`TrajectoryBatch` holds ``B`` runs on one time grid: ``to_pandas()`` gives the long
format (one row per run and sample, column ``run``), ``save``/``load`` a Parquet file, and
``metrics(specs)`` the vmapped metrics (:mod:`fuzzyflight.core.metrics`).

Several trajectories (one per controller) are written together by :func:`save_parquet`, and also
as CSV (:func:`save_csv`, the same long format, units in a companion table) and as a MATLAB
``.mat`` file (:func:`save_mat`, one struct per controller with named signals and their units).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pandas as pd

from .errors import ConfigError
from .run_setup import RunStatus, SignalTable, log_columns, resolve_signal

__all__ = ["Trajectory", "TrajectoryBatch", "save_parquet", "load_parquet", "save_csv", "save_mat", "mat_name"]


class _SignalAccess:
    signals: dict[str, np.ndarray]
    units: dict[str, str]

    def resolve(self, name: str) -> str:
        """Full name (``group.signal``) of ``name`` (see :func:`fuzzyflight.core.run_setup.resolve_signal`)."""
        return resolve_signal(name, self.signals)

    def __getitem__(self, name: str) -> np.ndarray:
        key = self.resolve(name)
        return self.t if key == "t" else self.signals[key]  # type: ignore[attr-defined]

    def unit(self, name: str) -> str:
        key = self.resolve(name)
        return "s" if key == "t" else self.units[key]

    #: ``metrics.evaluate`` for one run, ``metrics.evaluate_batch`` for a batch (set by each class).
    _evaluator: ClassVar[str]

    def metrics(self, specs: Sequence[Any]):
        """The metrics of ``specs`` (:class:`~fuzzyflight.core.metrics.MetricOptions` or dicts): a list of
        :class:`~fuzzyflight.core.metrics.MetricValue` for a trajectory, a
        :class:`~fuzzyflight.core.metrics.BatchMetrics` for a batch."""
        from . import metrics

        return getattr(metrics, self._evaluator)(self, specs)


def _tables(table: SignalTable) -> tuple[dict[str, str], dict[str, str]]:
    return {f"{g}.{n}": u for g, n, u, _ in table}, {f"{g}.{n}": d for g, n, _, d in table}


@dataclasses.dataclass(frozen=True)
class Trajectory(_SignalAccess):
    """One simulated run.

    Attributes
    ----------
    name
        Run label (usually the controller name).
    t
        Log times [s], shape ``(N,)``.
    signals
        ``{"group.name": array (N,)}``, see the module docstring.
    units, descriptions
        Per signal.
    status
        :class:`~fuzzyflight.core.run_setup.RunStatus`.
    t_fail
        Time [s] at which the run stopped being valid (``nan`` if completed).
    x_final
        State at the end of the run (or at failure), shape ``(n_x,)``.
    """

    name: str
    t: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    descriptions: dict[str, str]
    status: RunStatus
    t_fail: float
    x_final: np.ndarray
    meta: dict[str, Any] = dataclasses.field(default_factory=dict)
    _evaluator: ClassVar[str] = "evaluate"

    @classmethod
    def from_run(cls, out: Mapping, table: SignalTable, *, name: str, meta: dict | None = None) -> "Trajectory":
        """From the simulator's raw output of one run and its :func:`~fuzzyflight.core.run_setup.signal_table`."""
        units, descriptions = _tables(table)
        return cls(
            name=name,
            t=np.asarray(out["logs"]["t"]),
            signals=log_columns(out["logs"], table),
            units=units,
            descriptions=descriptions,
            status=RunStatus(int(out["status"])),
            t_fail=float(out["t_fail"]),
            x_final=np.asarray(out["x_final"]),
            meta=dict(meta or {}),
        )

    @property
    def completed(self) -> bool:
        return self.status == RunStatus.completed

    def to_pandas(self, signals: Iterable[str] | None = None) -> pd.DataFrame:
        """A DataFrame with column ``t`` then one column per signal (full names)."""
        keys = list(self.signals) if signals is None else [self.resolve(s) for s in signals]
        df = pd.DataFrame({"t": self.t, **{k: self.signals[k] for k in keys}})
        df.attrs["units"] = {"t": "s", **{k: self.units[k] for k in keys}}
        return df

    def _meta_json(self) -> dict:
        return dict(
            units=self.units,
            descriptions=self.descriptions,
            status=self.status.name,
            t_fail=self.t_fail,
            x_final=self.x_final.tolist(),
            meta=self.meta,
        )

    def save(self, path: str | Path) -> None:
        """Write to Parquet (signals as columns, metadata in the schema)."""
        save_parquet([self], path)

    @staticmethod
    def load(path: str | Path) -> "Trajectory | dict[str, Trajectory]":
        """Read a Parquet file written by :meth:`save` or :func:`save_parquet`.

        Returns the trajectory, or a dict by run name when the file holds several.
        """
        runs = load_parquet(path)
        return next(iter(runs.values())) if len(runs) == 1 else runs

    def plot(self, signals: Iterable[str], *, ax=None, reference: bool = True, **kw):
        """Plot signals against time; returns the matplotlib figure.

        Parameters
        ----------
        signals
            Names (short or full); with ``reference=True`` a ``state.s`` signal is drawn
            together with ``ref.s`` when that exists.
        ax
            An axes to draw into (all signals on one axes), else one subplot per signal.
        """
        from ..report.figures import plot_signals

        return plot_signals([self], list(signals), ax=ax, reference=reference, **kw)


@dataclasses.dataclass(frozen=True)
class TrajectoryBatch(_SignalAccess):
    """A batch of runs: every signal has shape ``(B, N)``; ``status`` has shape ``(B,)``."""

    name: str
    t: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    descriptions: dict[str, str]
    status: np.ndarray
    t_fail: np.ndarray
    x_final: np.ndarray
    meta: dict[str, Any] = dataclasses.field(default_factory=dict)
    _evaluator: ClassVar[str] = "evaluate_batch"

    @classmethod
    def from_run(cls, out: Mapping, table: SignalTable, *, name: str, meta: dict | None = None) -> "TrajectoryBatch":
        """From the simulator's raw output of a batch and its :func:`~fuzzyflight.core.run_setup.signal_table`."""
        units, descriptions = _tables(table)
        t = np.asarray(out["logs"]["t"])
        return cls(
            name=name,
            t=t[0] if t.ndim == 2 else t,
            signals=log_columns(out["logs"], table),
            units=units,
            descriptions=descriptions,
            status=np.asarray(out["status"]),
            t_fail=np.asarray(out["t_fail"]),
            x_final=np.asarray(out["x_final"]),
            meta=dict(meta or {}),
        )

    def __len__(self) -> int:
        return int(self.status.shape[0])

    def run(self, i: int) -> Trajectory:
        """The ``i``-th run as a :class:`Trajectory`."""
        return Trajectory(
            name=f"{self.name}[{i}]",
            t=self.t,
            signals={k: v[i] for k, v in self.signals.items()},
            units=self.units,
            descriptions=self.descriptions,
            status=RunStatus(int(self.status[i])),
            t_fail=float(self.t_fail[i]),
            x_final=self.x_final[i],
            meta=dict(self.meta),
        )

    def runs(self) -> list[Trajectory]:
        return [self.run(i) for i in range(len(self))]

    def to_pandas(self, signals: Iterable[str] | None = None) -> pd.DataFrame:
        """Long format: one row per run and log sample, columns ``run``, ``t``, then one per signal
        (full names); units in ``df.attrs["units"]``."""
        keys = list(self.signals) if signals is None else [self.resolve(s) for s in signals]
        B, N = len(self), self.t.shape[0]
        df = pd.DataFrame(
            {
                "run": np.repeat(np.arange(B), N),
                "t": np.tile(self.t, B),
                **{k: np.asarray(self.signals[k]).reshape(B * N) for k in keys},
            }
        )
        df.attrs["units"] = {"t": "s", **{k: self.units[k] for k in keys}}
        return df

    def save(self, path: str | Path) -> None:
        """Write to Parquet: the long format of :meth:`to_pandas`; name, units, descriptions,
        status, ``t_fail``, ``x_final`` and metadata as JSON in the schema metadata under
        ``fuzzyflight.batch``."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pandas(self.to_pandas(), preserve_index=False)
        meta = dict(
            name=self.name,
            units=self.units,
            descriptions=self.descriptions,
            status=np.asarray(self.status).tolist(),
            t_fail=_json_floats(self.t_fail),
            x_final=np.asarray(self.x_final).tolist(),
            meta=self.meta,
        )
        table = table.replace_schema_metadata(
            {**(table.schema.metadata or {}), b"fuzzyflight.batch": json.dumps(meta).encode()}
        )
        pq.write_table(table, path)

    @classmethod
    def load(cls, path: str | Path) -> "TrajectoryBatch":
        """Read a file written by :meth:`save`."""
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        raw = (table.schema.metadata or {}).get(b"fuzzyflight.batch")
        if raw is None:
            raise ConfigError(
                "not a fuzzyflight trajectory-batch file (no 'fuzzyflight.batch' metadata)", source=str(path)
            )
        m = json.loads(raw)
        df = table.to_pandas()
        B = len(m["status"])
        N = len(df) // max(B, 1)
        return cls(
            name=m["name"],
            t=df["t"].to_numpy()[:N],
            signals={k: df[k].to_numpy().reshape(B, N) for k in m["units"]},
            units=m["units"],
            descriptions=m["descriptions"],
            status=np.asarray(m["status"], dtype=np.int32),
            t_fail=np.asarray([np.nan if v is None else v for v in m["t_fail"]], dtype=float),
            x_final=np.asarray(m["x_final"], dtype=float),
            meta=m["meta"],
        )


def _json_floats(a) -> list:
    """Floats for JSON (``nan`` as ``null``)."""
    return [None if not np.isfinite(v) else float(v) for v in np.asarray(a, dtype=float)]


def save_parquet(trajectories: list[Trajectory], path: str | Path) -> None:
    """Write several trajectories to one Parquet file.

    One row per logged sample; columns ``controller``, ``t``, then the signals (union
    over runs, missing ones empty). Units, status and metadata of each run are
    stored as JSON in the file's schema metadata under ``fuzzyflight``.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(_long_frame(trajectories), preserve_index=False)
    meta = {tr.name: tr._meta_json() for tr in trajectories}
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), b"fuzzyflight": json.dumps(meta).encode()})
    pq.write_table(table, path)


def load_parquet(path: str | Path) -> dict[str, Trajectory]:
    """Read a file written by :func:`save_parquet`; returns ``{run name: Trajectory}``."""
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    raw = (table.schema.metadata or {}).get(b"fuzzyflight")
    if raw is None:
        raise ConfigError("not a fuzzyflight trajectory file (no 'fuzzyflight' metadata)", source=str(path))
    meta = json.loads(raw)
    df = table.to_pandas()
    out = {}
    for name, m in meta.items():
        part = df[df["controller"] == name]
        cols = list(m["units"])
        out[name] = Trajectory(
            name=name,
            t=part["t"].to_numpy(),
            signals={k: part[k].to_numpy() for k in cols},
            units=m["units"],
            descriptions=m["descriptions"],
            status=RunStatus[m["status"]],
            t_fail=float(m["t_fail"]) if m["t_fail"] is not None else float("nan"),
            x_final=np.asarray(m["x_final"]),
            meta=m["meta"],
        )
    return out


def _long_frame(trajectories: list[Trajectory]) -> pd.DataFrame:
    """One row per logged sample: ``controller``, ``t``, then the signals (union over runs)."""
    frames = []
    for tr in trajectories:
        df = tr.to_pandas()
        df.insert(0, "controller", tr.name)
        frames.append(df)
    return pd.concat(frames, ignore_index=True)


def save_csv(trajectories: list[Trajectory], path: str | Path, units_path: str | Path | None = None) -> None:
    """Write several trajectories to one CSV file, the long format of :func:`save_parquet`.

    Parameters
    ----------
    trajectories
        The runs (one per controller).
    path
        The CSV file: header ``controller,t,<signal>,...`` (full signal names), one row per logged
        sample, numbers with 17 significant digits (float64 read back exactly).
    units_path
        If given, a CSV table ``signal,unit,description`` of every column (``t`` in s).
    """
    _long_frame(trajectories).to_csv(path, index=False, float_format="%.17g")
    if units_path is not None:
        rows = [("t", "s", "time")]
        for tr in trajectories:
            rows += [(k, tr.units[k], tr.descriptions.get(k, "")) for k in tr.signals]
        table = pd.DataFrame(list(dict.fromkeys(rows)), columns=["signal", "unit", "description"])
        table.drop_duplicates("signal").to_csv(units_path, index=False)


def mat_name(name: str) -> str:
    """A MATLAB identifier for ``name``: letters, digits and ``_``, starting with a letter, at
    most 63 characters (``fl-nominal`` → ``fl_nominal``, ``2dof`` → ``x2dof``)."""
    import re

    ident = re.sub(r"\W", "_", name, flags=re.ASCII)
    if not ident or not ident[0].isalpha():
        ident = "x" + ident
    return ident[:63]


def save_mat(trajectories: list[Trajectory], path: str | Path, info: Mapping[str, str] | None = None) -> None:
    """Write several trajectories to a MATLAB ``.mat`` file (version 5, read by MATLAB and Octave).

    Each run is one struct variable named after it (:func:`mat_name`), with the fields

    - ``name``: the run name as given, ``status``, ``t_fail`` [s] (``NaN`` when completed);
    - ``t``: the log times [s] as a column vector;
    - one struct per signal group (``state``, ``meas``, ``cmd``, ``input``, ``ref``, ``tel``,
      ``param``) with one column vector per signal: ``afflc.state.z``;
    - ``units`` and ``descriptions``: structs of the same shape holding text (``afflc.units.state.z``
      is ``'m'``, ``afflc.units.t`` is ``'s'``).

    The variable ``runs`` lists the run names as given (a cell array), ``variables`` the struct
    variable of each, in the same order; ``info`` (text fields, e.g. scenario and version) is
    written as the struct ``fuzzyflight``.
    """
    from scipy.io import savemat

    out: dict[str, Any] = {}
    for tr in trajectories:
        var = mat_name(tr.name)
        if var in out or var in ("runs", "variables", "fuzzyflight"):
            raise ConfigError(f"runs {tr.name!r} and another share the MATLAB variable name {var!r}")
        data: dict[str, Any] = {
            "name": tr.name,
            "status": tr.status.name,
            "t_fail": float(tr.t_fail),
            "t": np.asarray(tr.t, dtype=float),
        }
        units: dict[str, Any] = {"t": "s"}
        descriptions: dict[str, Any] = {"t": "time"}
        for key, values in tr.signals.items():
            group, _, sig = key.partition(".")
            g, field = mat_name(group), mat_name(sig or group)
            if field in data.get(g, {}):
                raise ConfigError(f"signals of {tr.name!r} share the MATLAB field name {g}.{field}")
            data.setdefault(g, {})[field] = np.asarray(values, dtype=float)
            units.setdefault(g, {})[field] = tr.units[key]
            descriptions.setdefault(g, {})[field] = tr.descriptions.get(key, "")
        out[var] = {**data, "units": units, "descriptions": descriptions}
    out["runs"] = np.array([tr.name for tr in trajectories], dtype=object)
    out["variables"] = np.array([mat_name(tr.name) for tr in trajectories], dtype=object)
    if info:
        out["fuzzyflight"] = {mat_name(k): str(v) for k, v in info.items()}
    savemat(path, out, oned_as="column", do_compression=True, long_field_names=True)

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

``traj["z"]`` resolves a short name when it is unique across groups,
otherwise use the full name (``traj["state.z"]``).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import pandas as pd

from .errors import ConfigError
from .signals import Signal
from .sim import RunStatus, Setup


def _signal_table(plant, controller, setup: Setup) -> list[tuple[str, str, str, str]]:
    """(group, name, unit, description) for every logged signal, in log order."""
    rows = []
    infos = plant.parameters()
    for group, sigs in (
        ("state", plant.state_signals),
        ("meas", plant.output_signals),
        ("cmd", plant.input_signals),
        ("input", plant.input_signals),
        ("ref", setup.reference.signals()),
        ("tel", controller.telemetry_signals),
        ("param", tuple(Signal(n, infos[n].unit, infos[n].doc) for n in sorted(set(setup.events.params)))),
    ):
        rows += [(group, s.name, s.unit, s.description) for s in sigs]
    return rows


def _columns(logs: dict, table) -> dict[str, np.ndarray]:
    """Split the raw logs into one array per signal (time on axis -1 after moving batch first)."""
    keymap = {"state": "x", "meas": "y", "cmd": "u_cmd", "input": "u"}
    counters: dict[str, int] = {}
    out = {}
    for group, name, _, _ in table:
        if group in keymap:
            i = counters.get(group, 0)
            counters[group] = i + 1
            out[f"{group}.{name}"] = np.asarray(logs[keymap[group]])[..., i]
        elif group == "ref":
            out[f"ref.{name}"] = np.asarray(logs["r"][name])
        elif group == "param":
            out[f"param.{name}"] = np.asarray(logs["param"][name])
        else:
            out[f"tel.{name}"] = np.asarray(logs["tel"][name])
    return out


class _SignalAccess:
    signals: dict[str, np.ndarray]

    def resolve(self, name: str) -> str:
        """Full name (``group.signal``) of ``name``."""
        if name in self.signals or name == "t":
            return name
        hits = [k for k in self.signals if k.split(".", 1)[1] == name]
        if len(hits) == 1:
            return hits[0]
        if not hits:
            raise ConfigError(f"no signal named {name!r}; known: {', '.join(self.signals)}")
        raise ConfigError(f"signal name {name!r} is ambiguous: use one of {', '.join(hits)}")

    def __getitem__(self, name: str) -> np.ndarray:
        key = self.resolve(name)
        return self.t if key == "t" else self.signals[key]  # type: ignore[attr-defined]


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
        :class:`~fuzzyflight.sim.RunStatus`.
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

    @classmethod
    def from_run(cls, out: dict, plant, controller, setup: Setup, *, name: str) -> "Trajectory":
        table = _signal_table(plant, controller, setup)
        return cls(
            name=name,
            t=np.asarray(out["logs"]["t"]),
            signals=_columns(out["logs"], table),
            units={f"{g}.{n}": u for g, n, u, _ in table},
            descriptions={f"{g}.{n}": d for g, n, _, d in table},
            status=RunStatus(int(out["status"])),
            t_fail=float(out["t_fail"]),
            x_final=np.asarray(out["x_final"]),
            meta={"plant": plant.name, "controller": controller.name},
        )

    @property
    def completed(self) -> bool:
        return self.status == RunStatus.completed

    def unit(self, name: str) -> str:
        key = self.resolve(name)
        return "s" if key == "t" else self.units[key]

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
        from .report.figures import plot_signals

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

    @classmethod
    def from_run(cls, out: dict, plant, controller, setup: Setup, *, name: str) -> "TrajectoryBatch":
        table = _signal_table(plant, controller, setup)
        t = np.asarray(out["logs"]["t"])
        return cls(
            name=name,
            t=t[0] if t.ndim == 2 else t,
            signals=_columns(out["logs"], table),
            units={f"{g}.{n}": u for g, n, u, _ in table},
            descriptions={f"{g}.{n}": d for g, n, _, d in table},
            status=np.asarray(out["status"]),
            t_fail=np.asarray(out["t_fail"]),
            x_final=np.asarray(out["x_final"]),
            meta={"plant": plant.name, "controller": controller.name},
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


def save_parquet(trajectories: list[Trajectory], path: str | Path) -> None:
    """Write several trajectories to one Parquet file.

    One row per logged sample; columns ``controller``, ``t``, then the signals (union
    over runs, missing ones empty). Units, status and metadata of each run are
    stored as JSON in the file's schema metadata under ``fuzzyflight``.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    frames = []
    for tr in trajectories:
        df = tr.to_pandas()
        df.insert(0, "controller", tr.name)
        frames.append(df)
    df = pd.concat(frames, ignore_index=True)
    table = pa.Table.from_pandas(df, preserve_index=False)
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

"""Read a results folder back: ``fuzzyflight run``'s (trajectories, metrics, manifest), an
experiment's (its tables), or a campaign store (one row per run), told apart by their manifest."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from ..core.errors import ConfigError, UnknownNameError
from ..core.trajectory import Trajectory, load_parquet, save_csv, save_mat

__all__ = [
    "ExperimentResults",
    "RunResults",
    "TRAJECTORY_FORMATS",
    "add_trajectory_formats",
    "check_trajectory_formats",
    "export_trajectories",
    "load_experiment",
    "load_results",
    "load_run",
    "split_formats",
]

#: Formats ``fuzzyflight run --formats`` writes the trajectories in (Parquet always).
TRAJECTORY_FORMATS = ("parquet", "csv", "mat")
#: The files each trajectory format adds to a run folder.
_TRAJECTORY_FILES = {
    "parquet": ("trajectories.parquet",),
    "csv": ("trajectories.csv", "signals.csv"),
    "mat": ("trajectories.mat",),
}


@dataclasses.dataclass(frozen=True)
class RunResults:
    """A ``fuzzyflight run`` results folder read back.

    Attributes
    ----------
    path
        The folder.
    manifest
        ``manifest.json``: versions, command, seed, resolved scenario, gains, statuses.
    metrics
        ``metrics.csv``: one row per controller and metric, columns
        ``scenario, controller, metric, value, unit, status, t_fail``.
    trajectories
        ``{controller: Trajectory}`` from ``trajectories.parquet`` (full signal names, units).
    """

    path: Path
    manifest: dict[str, Any]
    metrics: pd.DataFrame
    trajectories: dict[str, Trajectory]

    @property
    def scenario(self) -> str:
        """The scenario's name."""
        return str(self.manifest.get("scenario", {}).get("name", self.path.name))

    @property
    def controllers(self) -> list[str]:
        """The controllers, in run order."""
        return list(self.trajectories)

    @property
    def seed(self) -> int | None:
        return self.manifest.get("seed")

    def metrics_wide(self) -> pd.DataFrame:
        """One row per metric (``metric``, ``unit``), one column per controller."""
        df = self.metrics
        rows = list(dict.fromkeys(zip(df.metric, df.unit)))
        value = dict(zip(zip(df.controller, df.metric, df.unit), df.value))
        wide = pd.DataFrame(rows, columns=["metric", "unit"])
        for c in self.controllers:
            wide[c] = [value.get((c, m, u), float("nan")) for m, u in rows]
        return wide

    def value(self, controller: str, metric: str) -> float:
        """One metric value (``NaN`` for a failed run)."""
        if controller not in self.controllers:
            raise UnknownNameError("controller", controller, self.controllers, source=str(self.path))
        sel = self.metrics[(self.metrics.controller == controller) & (self.metrics.metric == metric)]
        if sel.empty:
            raise UnknownNameError("metric", metric, list(dict.fromkeys(self.metrics.metric)), source=str(self.path))
        return float(sel.value.iloc[0])

    def select(self, controllers: Iterable[str] | None = None) -> list[Trajectory]:
        """The trajectories of ``controllers`` (default all), each name checked."""
        if controllers is None:
            return list(self.trajectories.values())
        out = []
        for c in controllers:
            if c not in self.trajectories:
                raise UnknownNameError("controller", c, self.controllers, source=str(self.path))
            out.append(self.trajectories[c])
        return out

    def signals(self) -> list[str]:
        """Every logged signal (full names, union over the controllers, in log order)."""
        return list(dict.fromkeys(k for tr in self.trajectories.values() for k in tr.signals))

    def export(self, formats: Sequence[str], folder: str | Path | None = None) -> list[Path]:
        """Write the trajectories as ``csv`` and/or ``mat`` (see :func:`export_trajectories`) into
        ``folder`` (default: this results folder, without listing them in its manifest)."""
        return export_trajectories(self, formats, Path(folder) if folder is not None else self.path)


@dataclasses.dataclass(frozen=True)
class ExperimentResults:
    """An ``fuzzyflight experiment run`` results folder read back: ``manifest`` and the tables
    (``{file stem: DataFrame}`` of every CSV it lists)."""

    path: Path
    manifest: dict[str, Any]
    tables: dict[str, pd.DataFrame]

    @property
    def experiment(self) -> str:
        return str(self.manifest["experiment"])


def _folder(path: str | Path) -> Path:
    p = Path(path)
    if not p.exists():
        raise ConfigError("no such results folder; give the folder `fuzzyflight run --out` wrote", source=str(p))
    if not p.is_dir():
        raise ConfigError("is a file, not a results folder; give the folder that holds manifest.json", source=str(p))
    return p


def _manifest(p: Path) -> dict[str, Any]:
    f = p / "manifest.json"
    if not f.is_file():
        hint = " (a campaign store has campaign.json: use fuzzyflight.load_results)"
        raise ConfigError(f"not a fuzzyflight results folder: no manifest.json{hint}", source=str(p))
    try:
        data = json.loads(f.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, ValueError) as e:
        raise ConfigError(
            f"manifest.json is not JSON ({e}); was the folder written by fuzzyflight?", source=str(p)
        ) from None
    if not isinstance(data, dict):
        raise ConfigError("manifest.json is not a JSON object", source=str(p))
    return data


def load_run(path: str | Path) -> RunResults:
    """Read a ``fuzzyflight run`` results folder (``manifest.json``, ``metrics.csv``,
    ``trajectories.parquet``).

    Raises
    ------
    ConfigError
        The folder is missing, is not a ``run`` folder (an experiment's or a campaign's: the
        message says which reader to use), or lacks one of the three files.
    """
    p = _folder(path)
    if (p / "campaign.json").is_file():
        raise ConfigError("is a campaign results folder; read it with fuzzyflight.load_results", source=str(p))
    m = _manifest(p)
    if m.get("kind") == "compare":
        raise ConfigError(
            "is a comparison written by `fuzzyflight compare` (compare.csv), not a run's results", source=str(p)
        )
    if "experiment" in m:
        raise ConfigError(
            f"is the results folder of experiment {m['experiment']!r}, not of `fuzzyflight run`; "
            "read it with fuzzyflight.load_results",
            source=str(p),
        )
    for f in ("metrics.csv", "trajectories.parquet"):
        if not (p / f).is_file():
            raise ConfigError(f"{f} is missing (the manifest lists: {', '.join(m.get('files', []))})", source=str(p))
    metrics = pd.read_csv(p / "metrics.csv")
    metrics["t_fail"] = metrics["t_fail"].astype(float)
    trajectories = load_parquet(p / "trajectories.parquet")
    order = list(m.get("controllers", {})) or list(trajectories)
    trajectories = {n: trajectories[n] for n in order if n in trajectories} | trajectories
    return RunResults(path=p, manifest=m, metrics=metrics, trajectories=trajectories)


def load_experiment(path: str | Path) -> ExperimentResults:
    """Read a ``fuzzyflight experiment run`` results folder: its manifest and every CSV table."""
    p = _folder(path)
    m = _manifest(p)
    if "experiment" not in m:
        raise ConfigError("not an experiment's results folder (its manifest names no experiment)", source=str(p))
    tables = {Path(f).stem: pd.read_csv(p / f) for f in m.get("files", []) if f.endswith(".csv") and (p / f).is_file()}
    return ExperimentResults(path=p, manifest=m, tables=tables)


def load_results(path: str | Path) -> "RunResults | ExperimentResults | pd.DataFrame":
    """Read any fuzzyflight results folder, by what its manifest says it is.

    Returns
    -------
    RunResults
        For a ``fuzzyflight run`` folder (``manifest.json`` of a scenario run).
    ExperimentResults
        For a ``fuzzyflight experiment run`` folder (``manifest.json`` naming an experiment).
    pandas.DataFrame
        For a campaign store (``campaign.json``): one row per run, as
        :func:`fuzzyflight.campaign.load_results`.
    """
    p = _folder(path)
    if (p / "campaign.json").is_file():
        from ..campaign import load_results as load_campaign

        return load_campaign(p)
    m = _manifest(p)
    return load_experiment(p) if "experiment" in m else load_run(p)


def check_trajectory_formats(formats: Iterable[str]) -> tuple[str, ...]:
    """The trajectory formats of ``formats``, each known (``parquet``, ``csv``, ``mat``)."""
    items = [f.strip().lower() for f in formats]
    bad = [f for f in items if f not in TRAJECTORY_FORMATS]
    if bad:
        raise ConfigError(f"unknown trajectory format(s) {', '.join(bad)}; known: {', '.join(TRAJECTORY_FORMATS)}")
    return tuple(dict.fromkeys(items))


def export_trajectories(run: RunResults, formats: Sequence[str], folder: Path) -> list[Path]:
    """Write the trajectories of ``run`` into ``folder`` in ``formats``: ``csv`` gives
    ``trajectories.csv`` (the long format) and ``signals.csv`` (unit and description of each
    column), ``mat`` gives ``trajectories.mat`` (:func:`fuzzyflight.core.trajectory.save_mat`);
    ``parquet`` is the folder's own file and adds nothing. Returns the files written."""
    fmts = check_trajectory_formats(formats)
    trajs = list(run.trajectories.values())
    written = []
    if "csv" in fmts:
        save_csv(trajs, folder / "trajectories.csv", folder / "signals.csv")
        written += [folder / "trajectories.csv", folder / "signals.csv"]
    if "mat" in fmts:
        info = {
            "scenario": run.scenario,
            "fuzzyflight": str(run.manifest.get("fuzzyflight", "")),
            "seed": str(run.seed),
            "scenario_sha256": str(run.manifest.get("scenario_sha256", "")),
        }
        save_mat(trajs, folder / "trajectories.mat", info)
        written.append(folder / "trajectories.mat")
    return written


def add_trajectory_formats(folder: str | Path, formats: Sequence[str]) -> list[Path]:
    """Write the trajectories of the ``run`` folder ``folder`` in ``formats`` from its Parquet
    file, and list the new files in its ``manifest.json`` (so a later ``run --out`` into the same
    folder replaces them like its other files)."""
    run = load_run(folder)
    written = export_trajectories(run, formats, run.path)
    names = [str(p.relative_to(run.path)) for p in written]
    m = dict(run.manifest)
    m["files"] = sorted(set(m.get("files", [])) | set(names))
    m["trajectory_formats"] = ["parquet", *(f for f in check_trajectory_formats(formats) if f != "parquet")]
    tmp = run.path / ".manifest.json.tmp"
    tmp.write_text(json.dumps(m, indent=1, default=str))
    tmp.replace(run.path / "manifest.json")
    return written


def split_formats(text: str) -> tuple[str, tuple[str, ...]]:
    """``run --formats``: the figure formats and the trajectory formats of one comma-separated list
    (``png,svg,csv,mat``); the figures default to ``png`` when the list names only trajectory
    formats. Raises :class:`ConfigError` for a name that is neither."""
    from ..experiments import FORMATS

    items = [f.strip().lower() for f in text.split(",")]
    bad = [f for f in items if f not in FORMATS and f not in TRAJECTORY_FORMATS]
    if bad or not all(items):
        raise ConfigError(
            f"--formats {text!r}: unknown format(s) {', '.join(repr(f) for f in bad or [''])}; give comma-separated "
            f"figure formats ({', '.join(FORMATS)}) and trajectory formats ({', '.join(TRAJECTORY_FORMATS)})"
        )
    figures = [f for f in items if f in FORMATS]
    return ",".join(figures or ["png"]), check_trajectory_formats(f for f in items if f in TRAJECTORY_FORMATS)

"""``run``: simulate a scenario for several controllers, compute metrics, write the results folder.

Results-folder contract (stable; later features add files, never change these):

- ``metrics.csv``: long format, columns ``scenario,controller,metric,value,unit``;
- ``metrics.json``: the same rows as a list of objects (non-finite values as strings ``"inf"``/``"nan"``);
- ``trajectories.parquet``: one row per logged sample, columns ``controller``, ``t``, then signals;
- ``figures/*.png``;
- ``report.html``: self-contained;
- ``manifest.json``: versions, seed, resolved scenario and its SHA-256, run statuses.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import importlib.metadata as _md
import json
import math
import platform
import re
import sys
from pathlib import Path
from typing import Callable, Iterable

import pandas as pd

from .. import __version__, metrics as _metrics, registry as _registry
from ..errors import ConfigError
from ..scenarios import Scenario, load
from ..sim import simulate
from ..trajectory import Trajectory, save_parquet

@dataclasses.dataclass
class RunResult:
    """Trajectories and metrics of one scenario run for several controllers."""

    scenario: Scenario
    seed: int
    trajectories: dict[str, Trajectory]
    metrics: pd.DataFrame
    tables: dict[str, pd.DataFrame] = dataclasses.field(default_factory=dict)

    def metrics_wide(self) -> pd.DataFrame:
        """Metrics as a table: one row per metric (with unit), one column per controller."""
        df = self.metrics
        wide = df.pivot_table(index=["metric", "unit"], columns="controller", values="value", sort=False)
        wide = wide.reindex(columns=list(self.trajectories))
        return wide.reset_index()

    def value(self, controller: str, metric: str) -> float:
        """One metric value."""
        sel = self.metrics[(self.metrics.controller == controller) & (self.metrics.metric == metric)]
        if sel.empty:
            raise KeyError(f"{controller}/{metric}")
        return float(sel.value.iloc[0])


def run_scenario(
    scenario: Scenario | str,
    controllers: Iterable[str] | None = None,
    *,
    seed: int | None = None,
    gains: dict[str, dict] | None = None,
    progress: bool = False,
) -> RunResult:
    """Simulate ``scenario`` for each controller (default: the scenario's list) and compute its metrics.

    Parameters
    ----------
    scenario
        A :class:`~fuzzyflight.scenarios.Scenario`, a built-in name or a TOML path.
    controllers
        Controller names; each is configured from the scenario's ``[controller.<name>]`` table.
    seed
        Seed of the sensor noise and of stochastic controllers (default: the scenario's ``seed``).
    gains
        ``{controller: {gain: value}}`` overriding the scenario's configuration (e.g. tuned gains,
        see :func:`load_gains`).
    progress
        Show a progress bar (rich) while simulating.
    """
    sc = load(scenario) if isinstance(scenario, str) else scenario
    names = list(controllers) if controllers is not None else list(sc.spec.controllers)
    if not names:
        raise ConfigError("no controllers given")
    seed = sc.spec.seed if seed is None else int(seed)
    if seed < 0:
        raise ConfigError(f"seed must be >= 0, got {seed}")
    plant = sc.true_plant()
    setup = sc.setup(plant)
    gains = gains or {}
    for n in gains:
        if n not in names:
            raise ConfigError(f"gains given for controller {n!r}, which is not run (running: {', '.join(names)})")
    built = {n: sc.controller(n, **gains.get(n, {})) for n in names}  # validate all before the first (slow) simulation
    trajs: dict[str, Trajectory] = {}
    rows = []
    from ..progress import progress_bar

    with progress_bar(len(names), f"simulating {sc.name}", enabled=progress) as bar:
        for n, ctrl in built.items():
            tr = simulate(plant, ctrl, setup, seed, name=n)
            trajs[n] = tr
            for m in _metrics.evaluate(tr, sc.spec.metrics):
                rows.append(dict(scenario=sc.name, controller=n, metric=m.metric, value=m.value, unit=m.unit))
            bar.advance(n)
    df = pd.DataFrame(rows, columns=["scenario", "controller", "metric", "value", "unit"])
    result = RunResult(scenario=sc, seed=seed, trajectories=trajs, metrics=df)
    for hook in _registry.table_hook(sc.spec.plant.name):
        result.tables.update(hook(result))
    return result


def load_gains(path: str | Path) -> dict[str, dict]:
    """Read a gains file: TOML with one ``[controller.NAME]`` table per controller
    (the format ``fuzzyflight tune`` writes)."""
    from .. import _toml

    data = _toml.read(path, "gains file")
    extra = set(data) - {"controller", "meta"}
    if extra:
        raise ConfigError("unknown key (expected [controller.NAME] tables and an optional [meta])",
                          source=str(path), key=sorted(extra)[0])
    ctrl = data.get("controller", {})
    if not isinstance(ctrl, dict) or not all(isinstance(v, dict) for v in ctrl.values()):
        raise ConfigError("expected [controller.NAME] tables of gains", source=str(path), key="controller")
    return ctrl


def _versions() -> dict[str, str]:
    out = {"fuzzyflight": __version__, "python": sys.version.split()[0]}
    for pkg in ("jax", "jaxlib", "numpy", "scipy", "pandas", "pyarrow", "matplotlib", "pydantic", "rich"):
        try:
            out[pkg] = _md.version(pkg)
        except _md.PackageNotFoundError:
            out[pkg] = "not installed"
    return out


def manifest(result: RunResult, argv: list[str] | None = None) -> dict:
    """Provenance of a run: versions, platform, seed, resolved scenario and hash, statuses."""
    return {
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "versions": _versions(),
        "platform": platform.platform(),
        "command": argv if argv is not None else sys.argv,
        "seed": result.seed,
        "scenario_source": result.scenario.source,
        "scenario_sha256": result.scenario.digest(),
        "scenario": result.scenario.resolved(),
        "controllers": {n: {"status": tr.status.name, "t_fail": None if tr.completed else tr.t_fail}
                        for n, tr in result.trajectories.items()},
    }


def _json_value(v: float) -> float | str:
    return v if math.isfinite(v) else str(v)


def write_results(result: RunResult, out: str | Path, *, argv: list[str] | None = None,
                  figures: bool = True) -> Path:
    """Write the results folder (see the module docstring for its contract). Returns its path."""
    out = Path(out)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    result.metrics.to_csv(out / "metrics.csv", index=False)
    records = [{**r, "value": _json_value(r["value"])} for r in result.metrics.to_dict(orient="records")]
    (out / "metrics.json").write_text(json.dumps(records, indent=1))
    save_parquet(list(result.trajectories.values()), out / "trajectories.parquet")
    for title, df in result.tables.items():
        slug = re.sub(r"[^a-z0-9]+", "_", title.lower()).strip("_")
        name = slug if slug.startswith("table") else f"table_{slug}"
        df.to_csv(out / f"{name}.csv", index=False)
    files: dict[str, Path] = {}
    if figures:
        import matplotlib.pyplot as plt

        from ..report import default_figures

        for name, fig in default_figures(result).items():
            path = out / "figures" / f"{name}.png"
            fig.savefig(path, bbox_inches="tight")
            plt.close(fig)
            files[name] = path
    from ..report import render_report

    render_report(result, files, out / "report.html")
    (out / "manifest.json").write_text(json.dumps(manifest(result, argv), indent=1, default=str))
    return out

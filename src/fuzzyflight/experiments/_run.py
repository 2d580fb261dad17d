"""``run``: simulate a scenario for several controllers, compute metrics, write the results folder.

Results-folder contract (stable; later features add files, never change these):

- ``metrics.csv``: long format, columns ``scenario,controller,metric,value,unit,status,t_fail``
  (``status``: ``completed``, ``non_finite`` or ``out_of_bounds``; ``t_fail`` [s] the time a
  failed run stopped, empty when it completed; a failed run's values are empty (NaN): the
  metrics of a run that stopped early describe no closed loop);
- ``metrics.json``: the same rows as a list of objects (non-finite values as strings ``"inf"``/``"nan"``);
- ``trajectories.parquet``: one row per logged sample, columns ``controller``, ``t``, then signals;
- ``figures/*.png``;
- ``report.html``: self-contained;
- ``manifest.json``: versions, seed, resolved scenario and its SHA-256, run statuses.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import functools
import json
import math
import os
import platform
import sys
import tempfile
import time
from collections.abc import Iterable, Iterator
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd

from .. import __version__
from ..core import metrics as _metrics
from ..core import registry as _registry
from ..core.controller import Controller
from ..core.errors import ConfigError
from ..core.provenance import git_state, versions
from ..core.run_setup import RunStatus, log_columns, signal_table
from ..core.trajectory import Trajectory, TrajectoryBatch, save_parquet
from ..runtime import fast_loop as _fast
from ..runtime.devices import gc_paused
from ..runtime.devices import jit as _jit
from ..runtime.executables import Program
from ..scenarios import Scenario, load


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


def run_scenario(
    scenario: Scenario | str,
    controllers: Iterable[str] | None = None,
    *,
    seed: int | None = None,
    gains: dict[str, dict] | None = None,
    gains_source: str | None = None,
    noise_seeds: int = 0,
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
    noise_seeds
        Extra sensor-noise seeds (``seed + 1, ...``) simulated in the same batch as ``seed`` when
        the scenario has noise; their metrics are :attr:`RunResult.seed_metrics` (the spread
        figures draw from them). The trajectories and ``metrics`` are those of ``seed``.
    gains_source
        Where ``gains`` came from (a gains file): errors in them name it instead of the scenario.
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
    if len(set(names)) != len(names):
        raise ConfigError(f"controller(s) given twice: {', '.join(sorted({n for n in names if names.count(n) > 1}))}")
    if noise_seeds < 0:
        raise ConfigError(f"noise_seeds must be >= 0, got {noise_seeds}")
    seeds = [seed] + ([seed + 1 + i for i in range(noise_seeds)] if setup.has_noise else [])
    # validate every configuration, then trace every closed loop, before the first (slow) compilation
    built = {n: _build(sc, n, gains.get(n, {}), gains_source) for n in names}
    from ..core.progress import phase

    t0 = time.perf_counter()
    with phase(f"preparing {len(built)} closed loop(s)", enabled=progress), gc_paused():  # traced if not stored
        devices = jax.local_devices()  # one program per device when there are several (CPU: one per core)
        plans = {}
        for n, ctrl in built.items():
            table = signal_table(plant, ctrl, setup)
            plans[n] = (
                table,
                _metrics.MetricPlan(sc.spec.metrics, {f"{g}.{s}": u for g, s, u, _ in table}, source=sc.source),
            )
        setup.timing.check_size(sum(len(t) for t, _ in plans.values()), len(seeds), source=sc.source)
        programs = {
            group: _program(
                sc,
                plant,
                {n: built[n] for n in group},
                setup,
                seeds,
                devices[i],
                {n: gains_source for n in group if n in gains},
            )
            for i, group in enumerate(_groups(list(built), len(devices)))
        }
    t1 = time.perf_counter()
    outs, values_of = {}, {}
    with gc_paused():
        for group, group_outs in _compile_and_run(
            programs, progress=progress, title=f"compiling and simulating {sc.name}"
        ):
            for n, out in zip(group, group_outs):  # the metrics of each group while the others simulate
                table, plan = plans[n]
                out = outs[n] = dict(out, logs=_fast.log_layout(plant, built[n], setup).unpack(out["logs"]))
                values_of[n] = plan.batch(out["logs"]["t"][0], log_columns(out["logs"], table, only=plan.needed))
    t2 = time.perf_counter()
    trajs: dict[str, Trajectory] = {}
    rows, seed_rows = [], []
    for n, (table, plan) in plans.items():
        out = outs[n]
        batch = TrajectoryBatch.from_run(out, table, name=n, meta={"plant": plant.name, "controller": n})
        trajs[n] = dataclasses.replace(batch.run(0), name=n)
        values = values_of[n]  # (seeds, rows)
        status, t_fail = np.asarray(out["status"]).reshape(-1), np.asarray(out["t_fail"], dtype=float).reshape(-1)
        for i, s_i in enumerate(seeds):
            ok = int(status[i]) == RunStatus.completed
            st, tf = RunStatus(int(status[i])).name, (math.nan if ok else float(t_fail[i]))
            for j, m in enumerate(plan.names):
                v = float(values[i, j]) if ok else math.nan  # a failed run's metrics describe no closed loop
                if i == 0:
                    rows.append(
                        dict(
                            scenario=sc.name, controller=n, metric=m, value=v, unit=plan.units[m], status=st, t_fail=tf
                        )
                    )
                seed_rows.append(
                    dict(controller=n, seed=s_i, metric=m, value=v, unit=plan.units[m], status=st, t_fail=tf)
                )
    df = pd.DataFrame(rows, columns=["scenario", "controller", "metric", "value", "unit", "status", "t_fail"])
    result = RunResult(
        scenario=sc,
        seed=seed,
        trajectories=trajs,
        metrics=df,
        controllers=built,
        seeds=seeds,
        seed_metrics=pd.DataFrame(
            seed_rows, columns=["controller", "seed", "metric", "value", "unit", "status", "t_fail"]
        ),
        gains_source=gains_source,
    )
    for hook in _registry.table_hook(sc.spec.plant.name):
        result.tables.update({title: result.mark_failures(t) for title, t in hook(result).items()})
    result.timings.update(trace=t1 - t0, compile_and_simulate=t2 - t1, metrics_and_tables=time.perf_counter() - t2)
    return result


def _closed_loop_batch(plant, controllers, setup, keys):
    """The closed loops of a group of controllers over a batch of noise keys: one program
    (:func:`fuzzyflight.runtime.fast_loop.grouped_closed_loop`), ``B`` runs of each controller, logs packed (unpacked
    on the host: :func:`fuzzyflight.runtime.fast_loop.log_layout`); a name of its own, so that JAX's cache
    holds no copy of what the executable store holds."""
    loop = functools.partial(_fast.grouped_closed_loop, packed_logs=True)
    return jax.vmap(loop, in_axes=(None, None, None, 0))(plant, controllers, setup, keys)


_loop = _jit(_closed_loop_batch)

#: what a controller that cannot run a scenario raises while it is traced
_TRACE_ERRORS = (KeyError, TypeError, ValueError, IndexError)


def _groups(names: list[str], n_devices: int) -> list[tuple[str, ...]]:
    """The controllers split, in order, into one group per device (at most), sizes within one.

    A group is one program (:func:`_closed_loop_batch`): its controllers share one copy of the
    plant, its integration and the noise, so a group compiles in much less time than its
    controllers one by one (payload scenario, six controllers on one core: 3.7 s together,
    6.4 s one by one), and the groups compile and run in parallel, one per device."""
    k = max(1, min(n_devices, len(names)))
    size, extra = divmod(len(names), k)
    out, i = [], 0
    for g in range(k):
        j = i + size + (g < extra)
        out.append(tuple(names[i:j]))
        i = j
    return out


def _program(
    sc: Scenario,
    plant,
    controllers: dict[str, Controller],
    setup,
    seeds: list[int],
    device,
    gains_sources: dict[str, str],
):
    """The closed loops of ``controllers`` over ``seeds`` on ``device``, ready to run: from the
    executable store (:mod:`fuzzyflight.runtime.executables`) when it holds the program, otherwise traced now.

    Tracing evaluates each controller's ``init``/``step`` on abstract values, so a controller that
    cannot run this scenario (a reference signal it reads is missing, a gain of the wrong shape)
    fails here, with a :class:`ConfigError` that names it, before anything is compiled. A stored
    program was traced from the same static configuration by an earlier run, so it would trace again.
    ``gains_sources``: the gains file of each controller whose gains came from one.
    """
    keys = jax.vmap(jax.random.key)(jnp.asarray(seeds, dtype=jnp.int64))
    args = jax.device_put((plant, tuple(controllers.values()), setup, keys), device)

    def error(name: str, e: Exception) -> ConfigError:
        given = f" with the gains of {gains_sources[name]}" if name in gains_sources else ""
        return ConfigError(
            f"controller {name!r}{given} cannot run this scenario: {type(e).__name__}: {e}", source=sc.source
        )

    def trace():
        try:
            return _loop.trace(*args)
        except _TRACE_ERRORS as e:
            if len(controllers) == 1:
                raise error(next(iter(controllers)), e) from None
            for name, ctrl in controllers.items():  # which one? each traced alone (only on this path)
                try:
                    _loop.trace(args[0], (ctrl,), *args[2:])
                except _TRACE_ERRORS as e1:
                    raise error(name, e1) from None
            raise ConfigError(
                f"controllers {', '.join(controllers)} cannot run this scenario together: {type(e).__name__}: {e}",
                source=sc.source,
            ) from None

    return Program(f"{__name__}._closed_loop_batch", _loop, args, device, trace)


def _compile_and_run(programs: dict, *, progress: bool, title: str) -> Iterator[tuple[tuple[str, ...], tuple]]:
    """Run each program (loaded from the executable store, or lowered and compiled); they run in
    parallel threads (XLA releases the GIL), each on its device. Yields ``(group, host arrays of
    each controller)`` in the order of ``programs``, each as soon as it is there."""
    from concurrent.futures import ThreadPoolExecutor

    from ..core.progress import progress_bar

    def one(item):
        group, program = item
        return group, jax.device_get(program.run())

    workers = max(1, min(len(programs), os.cpu_count() or 1))
    n = sum(len(g) for g in programs)
    with progress_bar(n, title, enabled=progress) as bar, ThreadPoolExecutor(workers) as pool:
        for group, logs in pool.map(one, programs.items()):
            for name in group:
                bar.advance(name)
            yield group, logs


def _short_value(v: np.ndarray) -> float | str:
    if v.ndim == 0:
        return float(v)
    return "[" + ", ".join(f"{x:.4g}" for x in v.ravel()) + "]"


def _build(sc: Scenario, name: str, overrides: dict, source: str | None):
    """Controller ``name`` of ``sc`` with ``overrides``; an error caused by an override names ``source``."""
    try:
        return sc.controller(name, **overrides)
    except ConfigError as e:
        gain = (e.key or "").rsplit(".", 1)[-1]
        if source is not None and gain in overrides:
            raise ConfigError(e.detail, source=source, key=f"controller.{name}.{gain}") from None
        raise


def load_gains(path: str | Path) -> dict[str, dict]:
    """Read and check a gains file: TOML with one ``[controller.NAME]`` table per controller
    (the format ``fuzzyflight tune`` writes).

    Every error names the gains file: unknown controllers, unknown gains, values of the wrong
    type, shape or range.
    """
    from ..core import tomlio as _toml

    src = str(path)
    data = _toml.read(path, "gains file")
    extra = sorted(set(data) - {"controller", "meta"})
    if extra:
        raise ConfigError(
            "unknown key (expected [controller.NAME] tables and an optional [meta])", source=src, key=extra[0]
        )
    ctrl = data.get("controller", {})
    if not isinstance(ctrl, dict) or not all(isinstance(v, dict) for v in ctrl.values()):
        raise ConfigError("expected [controller.NAME] tables of gains", source=src, key="controller")
    if not ctrl:
        raise ConfigError("no [controller.NAME] table: the file sets no gains", source=src)
    for name, values in ctrl.items():
        info = _registry.controller(name, source=src, key=f"controller.{name}").parameters()
        for k, v in values.items():
            if k not in info:
                raise ConfigError(
                    _unknown(k, list(info), "gain", f" for controller {name!r}"),
                    source=src,
                    key=f"controller.{name}.{k}",
                )
            info[k].check(v, source=src, key=f"controller.{name}.{k}")
    return ctrl


def _unknown(name: str, known: list[str], what: str, where: str = "") -> str:
    import difflib

    close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
    hint = f"did you mean {close[0]!r}? " if close else ""
    return f"unknown {what} {name!r}{where}; {hint}accepted: {', '.join(known) or '(none)'}"


#: name prefix of what ``write_results`` writes before putting it in place (and of its write probe)
_PARTIAL = ".fuzzyflight-partial-"
_MANIFEST = "manifest.json"


def previous_results(out: str | Path) -> list[Path] | None:
    """The files of the results folder ``out`` as its ``manifest.json`` lists them (paths relative
    to ``out``, the manifest last), or ``None`` if ``out`` holds no fuzzyflight manifest (none, not
    JSON, no ``files`` list, or a listed path that leaves the folder)."""
    f = Path(out) / _MANIFEST
    try:
        data = json.loads(f.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    files = data.get("files") if isinstance(data, dict) else None
    if not isinstance(files, list) or not all(isinstance(p, str) and p for p in files):
        return None
    listed = [Path(p) for p in files]
    if any(p.is_absolute() or ".." in p.parts for p in listed):
        return None
    return [p for p in dict.fromkeys(listed) if p != Path(_MANIFEST)] + [Path(_MANIFEST)]


def _entries(folder: Path) -> list[Path]:
    """What ``folder`` holds, without the leftovers of an interrupted write of this tool."""
    return [p for p in folder.iterdir() if not p.name.startswith(_PARTIAL)]


def check_output_folder(out: str | Path, *, results: bool = True) -> Path:
    """Raise :class:`ConfigError` unless ``out`` can be a results folder (call before simulating).

    It must not exist yet, be empty, or hold a previous results folder: a ``manifest.json`` that
    lists its files (:func:`write_results` then replaces those files and keeps every other one).
    The folder, or its nearest existing ancestor, must let a folder be created in it: a real
    probe (a temporary folder made and removed there), so that ``/proc/x`` or a read-only disk is
    refused before anything is simulated. With ``results=False`` (folders other commands write
    into), only the probe is made.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError("exists and is not a folder; give a folder for the results", source=str(out))
    if results and out.is_dir() and _entries(out) and previous_results(out) is None:
        raise ConfigError(
            "is a non-empty folder that holds no fuzzyflight results (no manifest.json listing its "
            "files); refusing to write into it (nothing is deleted), give an empty or new folder "
            "as --out",
            source=str(out),
        )
    anc = out
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise ConfigError(f"cannot create the results folder: {anc} is a file", source=str(out))
    try:
        os.rmdir(tempfile.mkdtemp(prefix=_PARTIAL, dir=anc))
    except OSError as e:
        raise ConfigError(f"cannot create a folder in {anc}: {e.strerror or e}", source=str(out)) from None
    return out


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def _interrupts_held():
    """Ctrl-C (SIGINT) held back while the block runs and raised when it ends, so that the few
    renames that put a results folder in place are not cut in the middle (main thread only)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: got.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if got:
            raise KeyboardInterrupt


def _put_in_place(tmp: Path, out: Path) -> None:
    """Move the results written in ``tmp`` to ``out``: a rename if ``out`` does not exist, else
    the files the previous manifest lists are replaced (the manifest last), every other file stays."""
    import shutil

    if not out.exists():
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it 0700
        tmp.rename(out)
        return
    new = sorted((p.relative_to(tmp) for p in tmp.rglob("*") if p.is_file()), key=lambda p: p == Path(_MANIFEST))
    old = previous_results(out) or []
    clash = [p for p in new if (out / p).exists() and p not in old]
    if clash:
        raise ConfigError(
            f"{clash[0]} is not a file of the previous results (their manifest.json does not list it); "
            f"refusing to replace it, move it or give another --out",
            source=str(out),
        )
    with _interrupts_held():
        for p in old[:-1]:
            if (out / p).is_file() or (out / p).is_symlink():
                (out / p).unlink()
        for p in new:
            (out / p).parent.mkdir(parents=True, exist_ok=True)
            os.replace(tmp / p, out / p)
        for d in sorted({q for p in old for q in p.parents if q != Path(".")}, key=lambda q: -len(q.parts)):
            if (out / d).is_dir() and not any((out / d).iterdir()):
                (out / d).rmdir()
        for p in out.iterdir():  # what an interrupted write (or kill -9) left
            if p.name.startswith(_PARTIAL) and p != tmp:
                shutil.rmtree(p, ignore_errors=True)


def manifest(result: RunResult, argv: list[str] | None = None) -> dict:
    """Provenance of a run: versions, git commit, platform, seeds, resolved scenario and hash,
    the gains every controller ran with, statuses."""
    return {
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "fuzzyflight": __version__,
        "git": git_state(),
        "versions": versions(),
        "platform": platform.platform(),
        "command": argv if argv is not None else sys.argv,
        "seed": result.seed,
        "noise_seeds": result.seeds,
        "scenario_source": result.scenario.source,
        "scenario_sha256": result.scenario.digest(),
        "scenario": result.scenario.resolved(),
        "gains_file": result.gains_source,
        "gains": result.gains(),
        "controllers": {
            n: {"status": tr.status.name, "t_fail": None if tr.completed else tr.t_fail}
            for n, tr in result.trajectories.items()
        },
    }


def _json_value(v: float) -> float | str:
    return v if math.isfinite(v) else str(v)


#: Figure formats ``write_results`` can write.
FORMATS = ("png", "svg", "pdf")


def check_formats(formats: str | Iterable[str], dpi: int) -> tuple[str, ...]:
    """Validated figure formats (``"png,svg"`` or a list) and resolution."""
    items = [f.strip().lower() for f in (formats.split(",") if isinstance(formats, str) else formats)]
    if not items or not all(items):
        raise ConfigError(f"--formats needs comma-separated formats out of {', '.join(FORMATS)}, got {formats!r}")
    bad = [f for f in items if f not in FORMATS]
    if bad:
        raise ConfigError(f"unknown figure format(s) {', '.join(bad)}; known: {', '.join(FORMATS)}")
    if not (isinstance(dpi, int) and 30 <= dpi <= 1200):
        raise ConfigError(f"--dpi must be an integer in [30, 1200], got {dpi!r}")
    return tuple(dict.fromkeys(items))


def write_results(
    result: RunResult,
    out: str | Path,
    *,
    argv: list[str] | None = None,
    figures: bool = True,
    formats: str | Iterable[str] = ("png",),
    dpi: int = 200,
    progress: bool = False,
) -> Path:
    """Write the results folder (see the module docstring for its contract). Returns its path.

    Everything is written under a temporary name first (in ``out`` if it exists, else next to
    it) and then put in place (:func:`_put_in_place`): a new folder by one rename (with the
    permissions of the user's umask); into a previous results folder (one with a fuzzyflight
    ``manifest.json``) by replacing the files its manifest lists, keeping every other file (a
    user's ``notes.txt``); any other non-empty folder is refused (:func:`check_output_folder`).
    Interrupted (Ctrl-C), it leaves the folder as it was.
    """
    import shutil

    from ..core.progress import progress_bar
    from ..report.tables import write_table

    fmts = check_formats(formats, dpi)
    out = check_output_folder(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=_PARTIAL, dir=out if out.is_dir() else out.parent))
    saving = None
    try:
        (tmp / "figures").mkdir()
        saving = _draw_figures(result, tmp / "figures", fmts, dpi, progress) if figures else None
        t_files = time.perf_counter()
        with progress_bar(2 + len(result.tables), "writing results", enabled=progress) as bar:
            result.metrics.to_csv(tmp / "metrics.csv", index=False)
            records = [
                {**r, "value": _json_value(r["value"]), "t_fail": None if math.isnan(r["t_fail"]) else r["t_fail"]}
                for r in result.metrics.to_dict(orient="records")
            ]
            (tmp / "metrics.json").write_text(json.dumps(records, indent=1))
            write_table(result.metrics_table(), f"Metrics, {result.scenario.name}", tmp, "metrics_table")
            write_table(result.gains_table(), "Gains", tmp, "gains")
            if result.seed_metrics is not None and len(result.seeds) > 1:
                result.seed_metrics.to_csv(tmp / "metrics_seeds.csv", index=False)
            bar.advance("metrics")
            save_parquet(list(result.trajectories.values()), tmp / "trajectories.parquet")
            bar.advance("trajectories")
            for title, df in result.tables.items():
                from ..report.tables import slug

                name = slug(title)
                write_table(df, title, tmp, name if name.startswith("table") else f"table_{name}")
                bar.advance(title)
        t_saving = time.perf_counter()
        figs = saving.finish() if saving is not None else {}  # the figures the child has not saved yet
        t_report = time.perf_counter()
        from ..report import render_report

        render_report(result, figs, tmp / "report.html")
        result.timings["write_files"] = t_saving - t_files + time.perf_counter() - t_report
        if saving is not None:
            result.timings["save_figures"] = t_report - t_saving
        (tmp / _MANIFEST).write_text(
            json.dumps(
                {
                    **manifest(result, argv),
                    "timings_s": {k: round(v, 3) for k, v in result.timings.items()},
                    "figures": {n: c for n, (_, c) in figs.items()},
                    "files": sorted(str(p.relative_to(tmp)) for p in tmp.rglob("*") if p.is_file()),
                },
                indent=1,
                default=str,
            )
        )
        _put_in_place(tmp, out)
    except BaseException:
        if saving is not None:
            saving.reap(kill=True)
        raise
    finally:
        if saving is not None:
            saving.reap()
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return out


def _draw_figures(
    result: RunResult, folder: Path, formats: tuple[str, ...], dpi: int, progress: bool
) -> "_FigureSaving":
    """Start drawing and saving every figure that applies, in ``formats`` (see :class:`_FigureSaving`);
    the plant figures its hook draws at once are drawn here."""
    from ..core.progress import phase
    from ..report.figures import figure_drawers

    t0 = time.perf_counter()
    with phase("drawing figures", enabled=progress):
        made = figure_drawers(result)
    result.timings["draw_figures"] = time.perf_counter() - t0
    files = {name: ({f: folder / f"{name}.{f}" for f in formats}, caption) for name, (_, caption) in made.items()}
    return _FigureSaving(made, files, dpi, progress)


class _FigureSaving:
    """Figures being drawn and saved on two cores, while the caller writes the other result files.

    ``made`` is ``{name: (draw, caption)}`` (:func:`fuzzyflight.report.figures.figure_drawers`):
    each figure is drawn, saved and closed by whichever process takes it. A forked child starts
    at once; :meth:`finish` does the rest in this process and waits for the child. The two take
    the next figure from a pipe of figure numbers (whoever is free takes the next, so the shares
    balance themselves), and the child reports each figure it has saved on a second pipe: if it
    fails, nothing is lost, the figures it did not report are saved here. Agg rendering and PNG
    encoding hold the GIL, so threads do not help (≈ 10 % measured); a fork shares the results
    in memory without copying or pickling them. No fork where it is not available or not useful
    (one core, one figure, not Linux). The child touches only matplotlib and NumPy: JAX's fork
    warning is about its threads, which are idle here. The child ignores Ctrl-C (which the
    terminal sends to both): the parent, interrupted, ends it (:meth:`reap`)."""

    def __init__(self, made: dict, files: dict, dpi: int, progress: bool):
        self.made, self.files, self.dpi, self.progress = made, files, dpi, progress
        self.names = list(made)
        self.pid = 0
        self._todo = self._done = None
        if len(self.names) > 1 and sys.platform == "linux" and len(os.sched_getaffinity(0)) >= 2:
            self._fork()

    def _save(self, name: str) -> None:
        from ..report.style import figure_style

        with figure_style():
            fig = self.made[name][0]()
            for f, path in self.files[name][0].items():
                fig.savefig(path, dpi=self.dpi, metadata=_figure_metadata(f))
        if "matplotlib.pyplot" in sys.modules:  # a hook's pyplot figure (the report's own are not pyplot's)
            sys.modules["matplotlib.pyplot"].close(fig)

    def _take(self) -> int | None:
        """The next figure number nobody has taken (``None``: all taken)."""
        if self._todo is None:
            return None
        got = os.read(self._todo, 2)  # written at once, read two bytes at a time: atomic
        return int.from_bytes(got, "little") if len(got) == 2 else None

    def _fork(self) -> None:
        import warnings

        todo_r, todo_w = os.pipe()
        done_r, done_w = os.pipe()
        os.write(todo_w, b"".join(i.to_bytes(2, "little") for i in range(len(self.names))))
        os.close(todo_w)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            pid = os.fork()
        if pid == 0:  # the child: save until none is left, then leave without the parent's exit handlers
            code = 1
            try:
                import signal

                signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the parent, which ends the child
                os.close(done_r)
                self._todo = todo_r
                while (i := self._take()) is not None:
                    self._save(self.names[i])
                    os.write(done_w, i.to_bytes(2, "little"))
                code = 0
            finally:
                os._exit(code)
        os.close(done_w)
        self.pid, self._todo, self._done = pid, todo_r, done_r

    def reap(self, *, kill: bool = False) -> None:
        """Wait for the child (if any, and not waited for yet); ``kill``: end it first (the
        parent was interrupted or failed: what the child would save is not wanted)."""
        if self.pid and self._todo is not None:
            if kill:
                import signal

                os.kill(self.pid, signal.SIGKILL)
            os.close(self._todo)
            self._todo = None
            os.waitpid(self.pid, 0)

    def finish(self) -> dict[str, tuple[dict[str, Path], str]]:
        """Save the figures left, wait for the child; ``{name: ({fmt: path}, caption)}``."""
        from ..core.progress import progress_bar

        with progress_bar(len(self.names), "saving figures", enabled=self.progress) as bar:
            saved: set[int] = set()
            if self.pid:
                while (i := self._take()) is not None:
                    self._save(self.names[i])
                    saved.add(i)
                    bar.advance(self.names[i])
                self.reap()
                theirs = b""
                while chunk := os.read(self._done, 4096):
                    theirs += chunk
                os.close(self._done)
                for j in range(0, len(theirs) - 1, 2):
                    i = int.from_bytes(theirs[j : j + 2], "little")
                    saved.add(i)
                    bar.advance(self.names[i])
            for i, name in enumerate(self.names):  # all of them without a child; what a failed child left
                if i not in saved:
                    self._save(name)
                    bar.advance(name)
        return self.files


def _figure_metadata(fmt: str) -> dict:
    """Reproducible files: no creation date (SVG/PDF embed one by default)."""
    return {"svg": {"Date": None}, "pdf": {"CreationDate": None}}.get(fmt, {})

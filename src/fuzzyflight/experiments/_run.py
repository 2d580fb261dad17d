"""``run``: simulate a scenario for several controllers and compute their metrics (:func:`run_scenario`).

The noise seeds of the run are a :class:`fuzzyflight.Batch`; the controllers are split into one
group per device, each group one program of :func:`fuzzyflight.runtime.fast_loop.grouped_closed_loop`
over the batch (from the executable store when it holds it). The results folder is written by
:func:`fuzzyflight.experiments.write_results`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import time
from collections.abc import Iterable, Iterator

import jax
import numpy as np
import pandas as pd

from ..core import metrics as _metrics
from ..core import registry as _registry
from ..core.controller import Controller
from ..core.errors import ConfigError
from ..core.run_setup import RunStatus, log_columns, signal_table
from ..core.sim import Batch
from ..core.trajectory import Trajectory, TrajectoryBatch
from ..runtime import fast_loop as _fast
from ..runtime.devices import gc_paused
from ..runtime.devices import jit as _jit
from ..runtime.executables import Program
from ..scenarios import Scenario, load
from ._result import RunResult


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
    batch = Batch(seeds=seeds)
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
        setup.timing.check_size(sum(len(t) for t, _ in plans.values()), batch.size, source=sc.source)
        programs = {
            group: _program(
                sc,
                plant,
                {n: built[n] for n in group},
                setup,
                batch,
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
    batch: Batch,
    device,
    gains_sources: dict[str, str],
):
    """The closed loops of ``controllers`` over the runs of ``batch`` on ``device``, ready to run: from the
    executable store (:mod:`fuzzyflight.runtime.executables`) when it holds the program, otherwise traced now.

    Tracing evaluates each controller's ``init``/``step`` on abstract values, so a controller that
    cannot run this scenario (a reference signal it reads is missing, a gain of the wrong shape)
    fails here, with a :class:`ConfigError` that names it, before anything is compiled. A stored
    program was traced from the same static configuration by an earlier run, so it would trace again.
    ``gains_sources``: the gains file of each controller whose gains came from one.
    """
    args = jax.device_put((plant, tuple(controllers.values()), setup, batch.keys), device)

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


def _build(sc: Scenario, name: str, overrides: dict, source: str | None):
    """Controller ``name`` of ``sc`` with ``overrides``; an error caused by an override names ``source``."""
    try:
        return sc.controller(name, **overrides)
    except ConfigError as e:
        gain = (e.key or "").rsplit(".", 1)[-1]
        if source is not None and gain in overrides:
            raise ConfigError(e.detail, source=source, key=f"controller.{name}.{gain}") from None
        raise

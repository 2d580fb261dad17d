"""Execution: chunks of runs simulated with ``vmap``, on this machine or on a Dask cluster, each
finished chunk written to the store at once.

Backends.

``LocalBackend``
    In this process. A chunk is one metrics-only batched simulation whose runs are split over
    the XLA host devices (``fuzzyflight.configure``: one per core by default), so every core is
    used.
``DaskBackend``
    Chunks are Dask tasks. ``DaskBackend()`` starts a ``distributed.LocalCluster`` on the
    loopback interface (127.0.0.1; worker processes, one thread each, no dashboard);
    ``DaskBackend(scheduler="tcp://host:8786")`` joins an existing cluster. Each worker places
    its own devices (``devices_per_worker`` XLA host devices, default 1) before its first
    simulation; a LocalCluster worker is also pinned to as many cores of its own. The client
    writes every result as it arrives, so the workers need no shared file system; a chunk lost
    with a worker is rerun by Dask and written once.

The results do not depend on the backend, the chunk size or the number of workers: every run's
inputs are a pure function of (campaign seed, run index) (see :mod:`._sampling`).
"""

from __future__ import annotations

import dataclasses
import os
import re
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ._campaign import Campaign
from ._store import STATUS_ERROR, Store

__all__ = ["LocalBackend", "DaskBackend", "run_campaign", "simulate_runs", "plan_chunks", "CampaignRun"]


# -- the one place that talks to the simulator ---------------------------------------------
def _simulate_chunk(
    campaign: Campaign, case, local: np.ndarray, metric_specs
) -> tuple[dict[str, np.ndarray], dict[str, str], np.ndarray, np.ndarray]:
    """Simulate the runs ``local`` of ``case`` and return ``(metrics {name: (B,)}, units {name:
    unit}, status (B,), t_fail (B,))``.

    One call of :func:`fuzzyflight.batch_metrics` (``chunk_size`` = the chunk's length, already
    padded by the caller to the case's chunk shape): the metrics are reduced inside the jitted
    simulation, so the chunk's logs never reach the host.
    """
    from ..core.sim import batch_metrics

    plant, setup, ctrl = campaign.base(case)
    bm = batch_metrics(plant, ctrl, setup, campaign.batch(case, local), metric_specs, chunk_size=len(local))
    return dict(bm.values), dict(bm.units), np.asarray(bm.status), np.asarray(bm.t_fail, dtype=float)


def simulate_runs(campaign: Campaign, runs: np.ndarray, pad_to: int | None = None) -> pd.DataFrame:
    """Simulate the runs ``runs`` (all of one case) as one batch and return their rows.

    The batch is padded to ``pad_to`` runs (copies of the last one, dropped afterwards) so that
    every chunk of a case has one shape and compiles once. A diverged run keeps its status,
    failure time and ``NaN`` metrics; an exception raised by the chunk is recorded as status
    ``error`` with its text in every row of the chunk.
    """
    runs = np.asarray(runs, dtype=np.int64)
    cases, local = campaign.locate(runs)
    if len(set(cases.tolist())) != 1:
        raise ValueError("a chunk holds runs of one case only")
    case = campaign.cases[int(cases[0])]
    sc = campaign.scenarios[case.scenario]
    design = campaign.designs[case.scenario]
    n = len(runs)
    padded = np.concatenate([local, np.repeat(local[-1:], max(0, (pad_to or n) - n))])
    g, r = np.divmod(local, design.n_replicates)
    seeds = design.seeds(local)
    values = campaign.recorded_values(case, design.values(local))
    df = pd.DataFrame(
        {
            "run": runs,
            "scenario": sc.name,
            "controller": case.controller,
            "grid": g,
            "replicate": r,
            "seed": seeds,
            **{f"param.{p}": v for p, v in values.items()},
        }
    )
    try:
        metrics, units, status, t_fail = _simulate_chunk(campaign, case, padded, sc.spec.metrics)
    except Exception as e:  # recorded, never raised: the campaign goes on
        df["status"] = STATUS_ERROR
        df["error"] = f"{type(e).__name__}: {e}"
        df["t_fail"] = np.nan
        df.attrs["units"] = {}
        return df
    from ..core.run_setup import RunStatus

    status, t_fail = status[:n], t_fail[:n]
    names = [RunStatus(int(s)).name for s in status]
    df["status"] = names
    df["error"] = ["" if s == 0 else f"{nm} at t = {tf:.6g} s" for s, nm, tf in zip(status, names, t_fail)]
    df["t_fail"] = t_fail
    bad = status != 0
    for k, v in metrics.items():
        df[f"metric.{k}"] = np.where(bad, np.nan, v[:n])
    df.attrs["units"] = units
    return df


def plan_chunks(campaign: Campaign, done: np.ndarray, chunk_size: int) -> list[np.ndarray]:
    """The missing runs, case by case, in chunks of at most ``chunk_size`` consecutive runs."""
    missing = np.setdiff1d(np.arange(campaign.n_runs, dtype=np.int64), done)
    chunks = []
    for c in range(len(campaign.cases)):
        sel = missing[(missing // campaign.per_case) == c]
        chunks += [sel[i : i + chunk_size] for i in range(0, len(sel), chunk_size)]
    return chunks


# -- backends ---------------------------------------------------------------------------------
class LocalBackend:
    """Chunks run one after the other in this process, each spread over the host devices.

    Parameters
    ----------
    devices
        XLA host devices to shard each batch over (default ``"cores"``: every core), set with
        :func:`fuzzyflight.configure` unless JAX has already started in this process.
    """

    name = "local"

    def __init__(self, devices: int | str = "cores"):
        self.devices = devices

    def __enter__(self) -> "LocalBackend":
        _place_devices(self.devices)
        return self

    @property
    def devices_per_chunk(self) -> int:
        """Host devices one chunk is spread over (every device of this process; once entered)."""
        import jax

        return len(jax.local_devices())

    def __exit__(self, *exc) -> None:
        return None

    def map(
        self, campaign: Campaign, chunks: list[np.ndarray], pad_to: int
    ) -> Iterator[tuple[np.ndarray, pd.DataFrame]]:
        for ch in chunks:
            yield ch, simulate_runs(campaign, ch, pad_to)


_DEVICE_FLAG = re.compile(r"--xla_force_host_platform_device_count=\d+")


def _xla_flags(devices: int) -> str:
    flags = _DEVICE_FLAG.sub("", os.environ.get("XLA_FLAGS", "")).strip()
    return f"{flags} --xla_force_host_platform_device_count={int(devices)}".strip()


def _place_devices(devices: int | str) -> None:
    """Give this process ``devices`` XLA host devices if JAX has not started yet (else keep its count)."""
    from .. import configure

    configure(devices, strict=False)


def _worker_env(devices: int) -> dict[str, str]:
    """Environment of LocalCluster workers: their XLA host devices, one OpenMP thread, and this
    process's persistent compilation cache (if one is set), so workers compile once between them."""
    import jax

    env = {"XLA_FLAGS": _xla_flags(devices), "OMP_NUM_THREADS": "1"}
    cache = jax.config.jax_compilation_cache_dir
    if cache:
        env.update(
            JAX_COMPILATION_CACHE_DIR=str(cache),
            JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS=str(jax.config.jax_persistent_cache_min_compile_time_secs),
            JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES=str(jax.config.jax_persistent_cache_min_entry_size_bytes),
        )
    return env


_WORKER_CAMPAIGNS: dict[str, Campaign] = {}


def _pin_worker(devices: int) -> None:
    """Pin LocalCluster worker ``i`` to cores ``i·devices … (i+1)·devices − 1`` (modulo the cores
    this process may use), before JAX starts, so that XLA sizes its thread pool to them.

    Unpinned, each worker's XLA runtime spreads its small kernels over threads on every core,
    and two workers contend: 600 payload runs took 20.0 s on two unpinned workers, 15.3 s
    pinned, against 16–17 s for the local backend (docs/performance.md, campaigns)."""
    from distributed import get_worker

    from ..runtime.devices import backend_started

    name = get_worker().name
    if backend_started() or not isinstance(name, int) or not hasattr(os, "sched_setaffinity"):
        return
    cores = sorted(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cores[(name * devices + j) % len(cores)] for j in range(devices)})


def _dask_task(payload: dict[str, Any], runs: list[int], pad_to: int, devices: int, pin: bool) -> pd.DataFrame:
    """One chunk on a Dask worker: the campaign is rebuilt once per worker process. ``pin``:
    the worker belongs to a LocalCluster this backend started (see :func:`_pin_worker`)."""
    if pin:
        _pin_worker(devices)
    _place_devices(devices)
    camp = _WORKER_CAMPAIGNS.get(payload["digest"])
    if camp is None:
        camp = _WORKER_CAMPAIGNS[payload["digest"]] = Campaign.from_payload(payload)
    return simulate_runs(camp, np.asarray(runs, dtype=np.int64), pad_to)


class DaskBackend:
    """Chunks as tasks of a Dask distributed cluster (see the module docstring).

    Parameters
    ----------
    scheduler
        Address of an existing scheduler; ``None`` starts a LocalCluster on 127.0.0.1.
    n_workers
        Workers of the LocalCluster (default: one per core).
    devices_per_worker
        XLA host devices each worker uses (default 1: one core per worker).
    """

    name = "dask"

    def __init__(self, scheduler: str | None = None, *, n_workers: int | None = None, devices_per_worker: int = 1):
        self.scheduler = scheduler
        self.n_workers = n_workers or os.cpu_count() or 1
        self.devices = int(devices_per_worker)
        self.client = None
        self._cluster = None
        self._depth = 0

    def __enter__(self) -> "DaskBackend":
        """Start (or join) the cluster; nested ``with`` blocks share one cluster."""
        self._depth += 1
        if self.client is not None:
            return self
        from distributed import Client, LocalCluster

        if self.scheduler is None:
            self._cluster = LocalCluster(
                n_workers=self.n_workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=40,
                env=_worker_env(self.devices),
            )
            self.client = Client(self._cluster)
        else:
            self.client = Client(self.scheduler)
        return self

    @property
    def devices_per_chunk(self) -> int:
        """Host devices one chunk is spread over: those of the worker that runs it."""
        return self.devices

    def __exit__(self, *exc) -> None:
        self._depth -= 1
        if self._depth > 0:
            return
        if self.client is not None:
            self.client.close()
        if self._cluster is not None:
            self._cluster.close()
        self.client = self._cluster = None

    def map(
        self, campaign: Campaign, chunks: list[np.ndarray], pad_to: int
    ) -> Iterator[tuple[np.ndarray, pd.DataFrame]]:
        from distributed import as_completed

        payload = campaign.payload()
        [pf] = self.client.scatter([payload], broadcast=True)
        futures = {}
        for ch in chunks:
            f = self.client.submit(
                _dask_task,
                pf,
                [int(x) for x in ch],
                pad_to,
                self.devices,
                self._cluster is not None,
                pure=False,
                key=f"fuzzyflight-chunk-{payload['digest'][:10]}-{int(ch[0])}-{len(ch)}",
            )
            futures[f.key] = (f, ch)
        try:
            for f in as_completed([f for f, _ in futures.values()]):
                yield futures[f.key][1], f.result()
                f.release()
        finally:
            self.client.cancel([f for f, _ in futures.values()])


# -- the driver ---------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class CampaignRun:
    """What :func:`run_campaign` did: runs simulated now, skipped (already stored), failed, wall time."""

    store: Store
    simulated: int
    skipped: int
    failed: int
    wall_s: float


def run_campaign(
    campaign: Campaign | str | Path,
    out: str | Path,
    *,
    backend=None,
    chunk_size: int | None = None,
    progress: bool = False,
    on_chunk: Callable[[np.ndarray, pd.DataFrame], None] | None = None,
) -> CampaignRun:
    """Run (or resume) ``campaign`` into the results folder ``out``.

    Parameters
    ----------
    campaign
        A :class:`Campaign` or the path of a campaign TOML file.
    out
        Results folder (see :mod:`._store`); runs already stored there are skipped.
    backend
        :class:`LocalBackend` (default) or :class:`DaskBackend`.
    chunk_size
        Runs per vmapped batch (default: the spec's ``chunk_size``, else
        :func:`fuzzyflight.core.metrics.default_chunk_size` for the backend's devices per chunk);
        peak memory grows with it, not with the number of runs.
    progress
        Show a progress bar: runs done, failures, throughput.
    on_chunk
        Called with ``(runs, rows)`` after each chunk is written.
    """
    from ..core.progress import progress_bar

    camp = campaign if isinstance(campaign, Campaign) else Campaign.load(campaign)
    store = Store.open(out, camp)
    size = chunk_size or camp.spec.chunk_size
    if size is not None and (int(size) != size or size < 1):
        from ..core.errors import ConfigError

        raise ConfigError(f"chunk size must be an integer >= 1, got {size!r}")
    done = store.done_runs()
    backend = backend or LocalBackend()
    failed = simulated = 0
    t0 = time.perf_counter()
    with backend:
        if size is None:
            from ..core.metrics import default_chunk_size

            size = default_chunk_size(camp.log_bytes_per_run(), backend.devices_per_chunk, camp.per_case)
        size = int(size)
        chunks = plan_chunks(camp, done, size)
        todo = sum(len(c) for c in chunks)
        with progress_bar(todo, f"{camp.spec.name} ({len(done)} stored)", enabled=progress) as bar:
            for ch, df in backend.map(camp, chunks, min(size, camp.per_case)):
                store.write(df)
                simulated += len(df)
                failed += int((df["status"] != "completed").sum())
                rate = simulated / max(time.perf_counter() - t0, 1e-9)
                bar.update(advance=len(df), status=f"{failed} failed · {rate:.1f} runs/s")
                if on_chunk is not None:
                    on_chunk(ch, df)
    return CampaignRun(
        store=store, simulated=simulated, skipped=len(done), failed=failed, wall_s=time.perf_counter() - t0
    )

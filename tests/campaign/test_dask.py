"""The Dask backend on a two-worker LocalCluster (loopback): same store as the local backend,
and every run exactly once after a worker is killed mid-way."""

from __future__ import annotations

import os
import signal

import numpy as np
import pandas as pd
import pytest

from fuzzyflight.campaign import Campaign, DaskBackend, load_results, run_campaign

from .conftest import campaign_dict

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def backend():
    with DaskBackend(n_workers=2) as b:  # one cluster for the module (run_campaign re-enters it)
        yield b


def test_dask_store_equals_local_store(reference_store, tmp_path, backend):
    _, ref = reference_store
    assert backend.client.scheduler.address.startswith("tcp://127.0.0.1:")
    assert len(backend.client.scheduler_info()["workers"]) == 2
    res = run_campaign(Campaign.from_dict(campaign_dict()), tmp_path / "dask", backend=backend, chunk_size=3)
    assert res.simulated == 12
    pd.testing.assert_frame_equal(load_results(tmp_path / "dask"), ref, check_exact=True)


def test_killed_worker_still_completes_every_run_once(tmp_path, backend):
    """60 runs in 30 chunks of 2: after the first chunk is written, a worker with chunks in flight
    is killed (SIGKILL); Dask reruns its chunks on the other worker or on the restarted one."""
    camp = campaign_dict(runs=30)
    run_campaign(Campaign.from_dict(camp), tmp_path / "local", chunk_size=4)
    killed = []

    def kill_a_busy_worker(runs, rows):
        if killed:
            return
        busy = [w for w, keys in backend.client.processing().items() if keys]
        assert busy, "no chunk left in flight to kill"
        pid = backend.client.run(os.getpid, workers=[busy[0]])[busy[0]]
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    res = run_campaign(
        Campaign.from_dict(camp), tmp_path / "killed", backend=backend, chunk_size=2, on_chunk=kill_a_busy_worker
    )
    assert killed and res.simulated == 60
    assert killed[0] not in backend.client.run(os.getpid).values()  # the nanny started a new worker
    df = load_results(tmp_path / "killed")
    np.testing.assert_array_equal(df.run, np.arange(60))  # every run, once
    pd.testing.assert_frame_equal(df, load_results(tmp_path / "local"), check_exact=True)

"""Local execution: the parameters reach the simulation, results do not depend on the chunking,
an interrupted campaign resumes to the same store, a diverging run keeps the others."""

from __future__ import annotations

import copy

import numpy as np
import pandas as pd
import pytest
import tomli_w

from fuzzyflight.campaign import Campaign, Store, load_results, run_campaign
from fuzzyflight.core import tomlio as _toml
from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.metrics import evaluate
from fuzzyflight.core.sim import simulate
from fuzzyflight.scenarios import from_dict

from .conftest import SCENARIO, campaign_dict


def test_each_row_is_the_single_run_with_its_parameters(reference_store):
    """Rebuild two runs by hand (scenario file edited, one `simulate`) and compare every metric."""
    _, df = reference_store
    assert list(df.run) == list(range(12)) and set(df.status) == {"completed"}
    base = _toml.parse(open(SCENARIO).read(), SCENARIO)
    for i in (2, 9):
        row = df.iloc[i]
        d = copy.deepcopy(base)
        d["plant"]["true_params"] = {"k": float(row["param.plant.k"])}
        d["noise"] = {"q": float(row["param.scenario.noise.q"])}
        d["events"][0]["add"] = float(row["param.scenario.events.0.value"])
        d["controller"]["pd"]["kp"] = float(row["param.controller.pd.kp"])
        sc = from_dict(d)
        tr = simulate(sc.true_plant(), sc.controller("pd"), sc, seed=int(row["seed"]))
        for m in evaluate(tr, sc.spec.metrics):
            assert row[f"metric.{m.metric}"] == pytest.approx(m.value, rel=1e-9, abs=1e-12), m.metric
    assert df.loc[df.grid == 0, "param.controller.pd.kp"].eq(10.0).all()
    assert df.loc[df.grid == 1, "param.controller.pd.kp"].eq(20.0).all()
    # the sampled stiffness matters: rows of one grid point differ in control energy
    assert df.loc[df.grid == 0, "metric.control_energy_F"].std() > 0.01


def test_same_store_whatever_the_chunk_size(reference_store, tmp_path):
    ref_dir, ref = reference_store
    run_campaign(Campaign.from_dict(campaign_dict()), tmp_path / "c5", chunk_size=5)
    assert len(Store(tmp_path / "c5").parts()) == 3  # 12 runs of one case: 5, 5, 2
    pd.testing.assert_frame_equal(load_results(tmp_path / "c5"), ref, check_exact=True)
    assert Store(ref_dir).units() == {"rmse_q": "m", "control_energy_F": "(N)^2·s", "overshoot_q": "m"}


def test_default_chunk_size_is_runs_per_device_within_the_log_budget(reference_store, tmp_path, monkeypatch):
    """Without a chunk size (spec or call), chunks hold DEFAULT_RUNS_PER_DEVICE runs per device,
    fewer where their logs would exceed DEFAULT_CHUNK_BYTES, at least one per device; the store
    is the same as with any other chunking."""
    import jax

    from fuzzyflight.core import metrics

    n_dev = len(jax.local_devices())
    assert metrics.default_chunk_size(1000, 2) == 2 * metrics.DEFAULT_RUNS_PER_DEVICE
    assert metrics.default_chunk_size(metrics.DEFAULT_CHUNK_BYTES // 100, 2) == 100
    assert metrics.default_chunk_size(metrics.DEFAULT_CHUNK_BYTES // 101, 2) == 100  # a multiple of the devices
    assert metrics.default_chunk_size(2 * metrics.DEFAULT_CHUNK_BYTES, 3) == 3
    cap = 2 * metrics.DEFAULT_RUNS_PER_DEVICE
    assert metrics.default_chunk_size(1000, 2, runs=cap + 2) == cap // 2 + 2  # two even chunks, not cap + 2
    assert metrics.default_chunk_size(1000, 2, runs=7) == 8  # one chunk, padded to the devices
    _, ref = reference_store
    monkeypatch.setattr(metrics, "DEFAULT_RUNS_PER_DEVICE", 5)
    sizes = []
    run_campaign(
        Campaign.from_dict(campaign_dict(chunk_size=None)),
        tmp_path / "auto",
        on_chunk=lambda runs, rows: sizes.append(len(runs)),
    )
    per = metrics.default_chunk_size(1000, n_dev, runs=12)  # 5 per device at most, even chunks
    assert per <= 5 * n_dev and sizes == [min(per, 12 - i) for i in range(0, 12, per)]
    pd.testing.assert_frame_equal(load_results(tmp_path / "auto"), ref, check_exact=True)


class Interrupt(Exception):
    pass


def test_resumed_campaign_equals_an_uninterrupted_one(reference_store, tmp_path):
    _, ref = reference_store
    out = tmp_path / "resumed"
    seen = []

    def stop_after_two(runs, rows):
        seen.append(len(rows))
        if len(seen) == 2:
            raise Interrupt

    with pytest.raises(Interrupt):
        run_campaign(Campaign.from_dict(campaign_dict()), out, on_chunk=stop_after_two)
    store = Store(out)
    assert len(store.parts()) == 2 and len(store.done_runs()) == 8
    (store.runs_dir / ".tmp-deadbeef.parquet").write_bytes(b"half a file")  # a write cut by a crash
    res = run_campaign(Campaign.from_dict(campaign_dict()), out)
    assert (res.skipped, res.simulated) == (8, 4)
    assert not list(store.runs_dir.glob(".tmp-*"))
    pd.testing.assert_frame_equal(load_results(out), ref, check_exact=True)
    again = run_campaign(Campaign.from_dict(campaign_dict()), out)  # nothing left to do
    assert (again.skipped, again.simulated) == (12, 0)


def test_a_store_refuses_another_campaign(reference_store):
    from fuzzyflight.core.errors import ConfigError

    out, _ = reference_store
    with pytest.raises(ConfigError, match="holds another campaign"):
        run_campaign(Campaign.from_dict(campaign_dict(seed=99)), out)


def test_cli_runs_option_run_count_and_eta(tmp_path, capsys):
    """`campaign run --runs N` replaces the spec's replicates (another campaign: another digest);
    the command prints how many runs it will simulate and, after the first chunk, an estimate."""
    from fuzzyflight.cli import main

    spec = tmp_path / "c.toml"
    spec.write_text(f'name = "c"\nscenarios = ["{SCENARIO}"]\ncontrollers = ["pd"]\nruns = 5\nchunk_size = 1\n')
    out = tmp_path / "out"
    assert main(["campaign", "run", str(spec), "--out", str(out), "--runs", "2"]) == 0
    text = capsys.readouterr().out
    assert "campaign c: 2 runs = 1 scenario × controller pairs × 1 grid points × 2 replicates" in text
    assert "2 to simulate" in text and "first chunk: 1 runs in " in text and "the 1 runs left should take" in text
    assert len(load_results(out)) == 2
    assert main(["campaign", "run", str(spec), "--out", str(out), "--runs", "2", "--quiet"]) == 0
    assert "0 to simulate (2 already stored)" in capsys.readouterr().out
    assert main(["campaign", "run", str(spec), "--out", str(out), "--quiet"]) == 2  # 5 runs: another campaign
    assert "holds another campaign" in capsys.readouterr().err
    assert main(["campaign", "run", str(spec), "--out", str(out), "--runs", "0"]) == 2
    assert "--runs must be >= 1, got 0" in capsys.readouterr().err


def test_a_diverging_run_keeps_the_others(tmp_path):
    """K[0,1] = -30 N·s/m is negative damping: without a force limit those runs leave the
    bounds |q| <= 10 m."""

    def camp(values):
        return Campaign.from_dict(
            campaign_dict(
                controllers=["state-feedback"],
                runs=3,
                chunk_size=6,
                params={
                    "controller.state-feedback.K[0,1]": {"dist": "grid", "values": values},
                    "plant.k": {"dist": "uniform", "rel": 0.2},
                    "plant.u_max": {"dist": "choice", "values": [1e6]},
                },
            )
        )

    run_campaign(camp([6.0, -30.0]), tmp_path / "mixed")
    run_campaign(camp([6.0, 5.0]), tmp_path / "stable")  # same batch shape: compiled once
    mixed, stable = load_results(tmp_path / "mixed"), load_results(tmp_path / "stable")
    assert len(mixed) == 6 and len(Store(tmp_path / "mixed").parts()) == 1  # one batch of six
    bad = mixed[mixed.grid == 1]
    assert set(bad.status) == {"out_of_bounds"}
    assert bad.t_fail.between(0.0, 2.0).all() and bad["metric.rmse_q"].isna().all()
    assert all(e.startswith("out_of_bounds at t = ") for e in bad.error)
    good = mixed[mixed.grid == 0].reset_index(drop=True)
    assert set(good.status) == {"completed"} and good.t_fail.isna().all() and (good.error == "").all()
    cols = [c for c in stable.columns if c.startswith(("metric.", "param.")) or c == "seed"]
    stable = stable[stable.grid == 0].reset_index(drop=True)
    pd.testing.assert_frame_equal(good[cols], stable[cols], rtol=1e-12)


def test_an_exception_in_a_chunk_is_recorded_then_retried(tmp_path, monkeypatch):
    from fuzzyflight.campaign import _execute

    def boom(campaign, case, local, specs):
        raise RuntimeError("device lost")

    camp = Campaign.from_dict(campaign_dict())
    monkeypatch.setattr(_execute, "_simulate_chunk", boom)
    res = run_campaign(camp, tmp_path / "e")
    df = load_results(tmp_path / "e")
    assert res.failed == 12 and set(df.status) == {"error"} and set(df.error) == {"RuntimeError: device lost"}
    assert np.isfinite(df["param.plant.k"]).all()  # the sampled values are still recorded
    monkeypatch.undo()
    res = run_campaign(camp, tmp_path / "e")  # error parts are rerun
    assert res.simulated == 12 and set(load_results(tmp_path / "e").status) == {"completed"}


def test_sampled_event_time_moves_the_event(tmp_path):
    """``scenario.events.0.t``: each row equals the single run of the scenario with that event time."""
    spec = campaign_dict(runs=3, params={"scenario.events.0.t": {"dist": "uniform", "low": 0.3, "high": 1.7}})
    out = tmp_path / "ev_t"
    run_campaign(Campaign.from_dict(spec), out)
    df = load_results(out)
    times = df["param.scenario.events.0.t"].to_numpy()
    assert len(set(times)) == 3 and np.all((times >= 0.3) & (times <= 1.7))
    base = _toml.parse(open(SCENARIO).read(), SCENARIO)
    for _, row in df.iterrows():
        d = copy.deepcopy(base)
        d["events"][0]["t"] = float(row["param.scenario.events.0.t"])
        sc = from_dict(d)
        tr = simulate(sc.true_plant(), sc.controller("pd"), sc, seed=int(row["seed"]))
        jump = tr.t[np.argmax(tr["param.m"] > 1.25)]
        assert jump == pytest.approx(np.ceil(row["param.scenario.events.0.t"] / 0.01 - 1e-9) * 0.01, abs=1e-9)
        for m in evaluate(tr, sc.spec.metrics):
            assert row[f"metric.{m.metric}"] == pytest.approx(m.value, rel=1e-9, abs=1e-12), m.metric
    # an event time outside the run is refused before anything runs
    bad = campaign_dict(params={"scenario.events.0.t": {"dist": "uniform", "low": 1.0, "high": 3.0}})
    with pytest.raises(ConfigError, match="outside the declared range"):
        Campaign.from_dict(bad)


def test_sampled_disturbance_fields_reach_the_waveform(tmp_path):
    """``scenario.disturbances.<i>.<field>``: two sine terms on one channel and a step on another;
    each row equals the single run of the scenario file with those values written in, and the
    sampled amplitude changes the result."""
    base = _toml.parse(open(SCENARIO).read(), SCENARIO)
    base["disturbances"] = [
        {"channel": "dynamics.F_d", "kind": "sine", "amplitude": 0.5, "frequency": 2.0},
        {"channel": "output.q", "kind": "step", "value": 0.01, "t0": 0.5},
        {"channel": "dynamics.F_d", "kind": "sine", "amplitude": 0.2, "frequency": 5.0},
    ]
    scen = tmp_path / "osc-dist.toml"
    scen.write_text(tomli_w.dumps(base))
    spec = campaign_dict(
        runs=3,
        scenarios=[str(scen)],
        params={
            "scenario.disturbances.0.amplitude": {"dist": "uniform", "low": 0.0, "high": 2.0},
            "scenario.disturbances.2.frequency": {"dist": "uniform", "rel": 0.5},
            "scenario.disturbances.1.value": {"dist": "uniform", "low": -0.05, "high": 0.05},
        },
    )
    out = tmp_path / "dist"
    run_campaign(Campaign.from_dict(spec), out)
    df = load_results(out)
    assert df["param.scenario.disturbances.2.frequency"].between(2.5, 7.5).all()
    for _, row in df.iterrows():
        d = copy.deepcopy(base)
        for i, f in ((0, "amplitude"), (2, "frequency"), (1, "value")):
            d["disturbances"][i][f] = float(row[f"param.scenario.disturbances.{i}.{f}"])
        sc = from_dict(d)
        tr = simulate(sc.true_plant(), sc.controller("pd"), sc, seed=int(row["seed"]))
        for m in evaluate(tr, sc.spec.metrics):
            assert row[f"metric.{m.metric}"] == pytest.approx(m.value, rel=1e-9, abs=1e-12), m.metric
    assert df["metric.control_energy_F"].nunique() == 3
    # a field the entry does not set, and a disturbance that does not exist, are unknown paths
    for path in ("scenario.disturbances.0.value", "scenario.disturbances.3.amplitude"):
        with pytest.raises(ConfigError, match="scenario.disturbances.0.amplitude"):
            Campaign.from_dict(campaign_dict(scenarios=[str(scen)], params={path: {"dist": "uniform", "rel": 0.1}}))
    # a negative frequency is outside the declared range
    with pytest.raises(ConfigError, match="outside the declared range"):
        Campaign.from_dict(
            campaign_dict(
                scenarios=[str(scen)],
                params={"scenario.disturbances.0.frequency": {"dist": "uniform", "low": -1.0, "high": 1.0}},
            )
        )

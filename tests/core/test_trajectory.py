"""Trajectory: named signals, units, pandas, Parquet round trip, plotting."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.sim import simulate
from fuzzyflight.core.trajectory import Trajectory, TrajectoryBatch, load_parquet, save_parquet


@pytest.fixture(scope="module")
def runs():
    from fuzzyflight.scenarios import load

    sc = load("oscillator-regulation")
    plant = sc.true_plant()
    a = simulate(plant, sc.controller("state-feedback"), sc, 0, name="sf")
    b = simulate(plant, sc.controller("state-feedback", K=[[5.0, 1.0]]), sc, 1, name="soft")
    return a, b


def test_signals_units_and_names(runs):
    a, _ = runs
    assert a.unit("state.q") == "m" and a.unit("cmd.F") == "N" and a.unit("ref.dq") == "m/s" and a.unit("t") == "s"
    np.testing.assert_array_equal(a["cmd.F"], a.signals["cmd.F"])
    assert (
        a["q"] is a.signals["state.q"]
    )  # state.q over meas.q / ref.q (one rule: fuzzyflight.core.run_setup.resolve_signal)
    with pytest.raises(ConfigError, match="ambiguous: use one of cmd.F, input.F"):
        a["F"]
    assert a["dq"] is a.signals["ref.dq"]
    with pytest.raises(ConfigError, match="no signal named 'altitude'"):
        a["altitude"]


def test_to_pandas(runs):
    a, _ = runs
    df = a.to_pandas(["state.q", "cmd.F"])
    assert list(df.columns) == ["t", "state.q", "cmd.F"]
    assert df.attrs["units"] == {"t": "s", "state.q": "m", "cmd.F": "N"}
    assert len(df) == len(a.t) == 1000


def test_parquet_round_trip(runs, tmp_path):
    a, b = runs
    a.save(tmp_path / "one.parquet")
    back = Trajectory.load(tmp_path / "one.parquet")
    assert back.name == "sf" and back.status == a.status and back.units == a.units
    for k in a.signals:
        np.testing.assert_array_equal(back[k], a[k])
    save_parquet([a, b], tmp_path / "two.parquet")
    both = load_parquet(tmp_path / "two.parquet")
    assert list(both) == ["sf", "soft"]
    np.testing.assert_array_equal(both["soft"]["state.q"], b["state.q"])
    np.testing.assert_array_equal(both["soft"].x_final, b.x_final)


def test_plot_draws_signal_and_reference(runs):
    a, _ = runs
    fig = a.plot(["state.q", "cmd.F"])
    ax_q, ax_f = fig.axes
    assert len(ax_q.lines) == 2  # signal + dashed reference
    np.testing.assert_array_equal(ax_q.lines[0].get_ydata(), a["state.q"])
    assert ax_q.get_ylabel() == "q [m]" and ax_f.get_ylabel() == "F [N]"
    assert len(ax_f.lines) == 1


@pytest.fixture(scope="module")
def batch():
    from fuzzyflight.core.sim import Batch, simulate_batch
    from fuzzyflight.scenarios import from_dict

    sc = from_dict(
        {
            "name": "unstable",
            "controllers": ["state-feedback"],
            "plant": {"name": "unstable-first-order"},
            "time": {"duration": 1.0, "dt": 0.01, "control_period": 0.01, "log_period": 0.05},
            "controller": {"state-feedback": {"K": 0.0}},
        }
    )
    plants = Batch(seeds=3, plant={"a": [-1.0, 2000.0, 0.5]})  # the middle one overflows
    return simulate_batch(sc.true_plant(), sc.controller("state-feedback"), sc, plants, name="sweep")


def test_batch_to_pandas_is_long_with_a_run_column(batch):
    df = batch.to_pandas(["s", "cmd.u"])
    B, N = len(batch), batch.t.size
    assert list(df.columns) == ["run", "t", "state.s", "cmd.u"] and len(df) == B * N == 3 * 20
    assert df.attrs["units"]["t"] == "s"
    part = df[df.run == 2]
    np.testing.assert_array_equal(part["t"], batch.t)
    np.testing.assert_array_equal(part["state.s"], batch.signals["state.s"][2])


def test_batch_parquet_round_trip(batch, tmp_path):
    assert batch.status.tolist() == [0, 1, 0]
    batch.save(tmp_path / "b.parquet")
    back = TrajectoryBatch.load(tmp_path / "b.parquet")
    assert back.name == "sweep" and back.units == batch.units and back.descriptions == batch.descriptions
    assert back.meta == batch.meta and back.status.tolist() == [0, 1, 0]
    np.testing.assert_array_equal(back.t, batch.t)
    np.testing.assert_array_equal(back.t_fail, batch.t_fail)  # nan where completed
    np.testing.assert_array_equal(back.x_final, batch.x_final)
    for k in batch.signals:
        np.testing.assert_array_equal(back.signals[k], batch.signals[k])
    m = back.metrics([{"kind": "peak_to_peak", "signals": ["s"]}])
    np.testing.assert_allclose(m.values["peak_to_peak_s"], np.ptp(batch.signals["state.s"], axis=1), rtol=1e-12)
    batch.run(0).save(tmp_path / "one.parquet")  # a single-trajectory file is not a batch file
    with pytest.raises(ConfigError, match="not a fuzzyflight trajectory-batch file"):
        TrajectoryBatch.load(tmp_path / "one.parquet")

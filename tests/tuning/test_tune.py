"""The tuning driver on a 3-s PD scenario: improvement, reproducibility, bounds, divergence,
Ctrl-C, the gains file round trip, and the optimisers behind the common interface."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.sim import simulate
from fuzzyflight.experiments import load_gains, run_scenario
from fuzzyflight.scenarios import load
from fuzzyflight.tuning import evaluate_cost, make_optimizer, tune

from .conftest import PD_TOML


def test_lahc_improves_a_deliberately_bad_start(pd_scenario):
    res = tune("pd", pd_scenario, budget=150, chains=1, seed=0)
    assert res.n_evaluations == 150 and res.n_rounds == 150
    assert res.best_cost < 0.25 * res.initial_cost
    # the best gains are much stiffer than the start kp = 0.2, kd = 0.02
    assert res.best_gains["kp"] > 1.0
    # the running best never increases and ends at the best
    best = res.history["best"].to_numpy()
    assert np.all(np.diff(best) <= 0) and best[-1] == res.best_cost
    assert res.history["accepted"].iloc[1:].notna().all()


def test_same_seed_same_history_other_seed_other_history(pd_scenario):
    a = tune("pd", pd_scenario, budget=16, chains=2, seed=7)
    b = tune("pd", pd_scenario, budget=16, chains=2, seed=7)
    c = tune("pd", pd_scenario, budget=16, chains=2, seed=8)
    cols = [k for k in a.history.columns if k != "wall_s"]
    pd.testing.assert_frame_equal(a.history[cols], b.history[cols])
    assert not np.allclose(a.history["gain.kp"], c.history["gain.kp"])


@pytest.mark.parametrize("method", ["lahc", "random", "cma", "tpe"])
def test_every_method_respects_the_bounds_and_is_reproducible(pd_scenario, method):
    bounds = {"bounds": {"kp": [0.5, 20.0], "u0": [-0.1, 0.1]}}
    a = tune("pd", pd_scenario, method=method, budget=12, chains=3, seed=2, bounds=bounds)
    h = a.history
    assert a.n_evaluations == len(h) - 1 <= 12
    for name, lo, hi in [("kp", 0.5, 20.0), ("kd", 0.01, 100.0), ("u0", -0.1, 0.1)]:
        assert h[f"gain.{name}"].between(lo, hi).all(), name
    # strictly better than the deliberately bad start, by the margin each method reached when this
    # test was written (best / initial: lahc 0.989, random 0.305, cma 0.708, tpe 0.513)
    assert a.best_cost < {"lahc": 0.995, "random": 0.35, "cma": 0.8, "tpe": 0.6}[method] * a.initial_cost
    assert a.best_cost == h["cost"].min()
    b = tune("pd", pd_scenario, method=method, budget=12, chains=3, seed=2, bounds=bounds)
    np.testing.assert_array_equal(a.history["cost"], b.history["cost"])


def test_diverging_candidates_are_penalised_not_fatal(pd_scenario):
    # kp up to 1e6 with a 10 ms RK4 step: many candidates blow up (non-finite state);
    # large |u0| pushes q out of the scenario's bounds [-3, 3]
    cost = {"terms": [{"kind": "ise", "signals": ["q"]}], "divergence_penalty": 1e3}
    res = tune(
        "pd",
        pd_scenario,
        method="random",
        budget=24,
        chains=4,
        seed=0,
        cost=cost,
        bounds={"bounds": {"kp": [1e3, 1e6], "u0": [-1e3, 1e3]}},
    )
    h = res.history
    assert h["diverged"].sum() >= 3
    bad = h[h["diverged"]]
    assert np.isfinite(bad["cost"]).all() and (bad["cost"] >= 1e3).all() and (bad["cost"] <= 2e3).all()
    assert np.isfinite(h.filter(like="term.").to_numpy()).all()
    assert not h.loc[h["cost"].idxmin(), "diverged"] or h["diverged"].all()


def test_ctrl_c_stops_cleanly_and_keeps_the_best(pd_scenario, tmp_path):
    def stop(info):
        if info["round"] == 3:
            raise KeyboardInterrupt

    res = tune("pd", pd_scenario, budget=100, seed=0, callback=stop, out=tmp_path / "out")
    assert res.interrupted and res.n_rounds == 3 and res.n_evaluations == 3
    assert res.best_cost == res.history["cost"].min()
    gains = load_gains(tmp_path / "out" / "best_gains.toml")
    assert gains["pd"]["kp"] == pytest.approx(res.best_gains["kp"], rel=0, abs=0)
    assert len(pd.read_parquet(tmp_path / "out" / "history.parquet")) == 4


def test_best_gains_file_round_trips_into_run(pd_path, tmp_path):
    res = tune("pd", pd_path, budget=20, chains=2, seed=3, out=tmp_path / "t")
    files = {p.name for p in (tmp_path / "t").iterdir()}
    assert {"best_gains.toml", "history.parquet", "convergence.png", "summary.json"} <= files
    gains = load_gains(tmp_path / "t" / "best_gains.toml")
    assert gains == {"pd": res.best_gains}
    run = run_scenario(str(pd_path), ["pd"], gains=gains)
    tr = run.trajectories["pd"]
    c, _ = evaluate_cost(
        res.cost,
        tr.t,
        {k: v[None] for k, v in tr.signals.items()},
        np.array([int(tr.status)]),
        np.array([tr.t_fail]),
        3.0,
    )
    assert c[0] == pytest.approx(res.best_cost, rel=1e-9)
    # and it is better than the scenario's own gains
    assert run.value("pd", "rmse_q") < run_scenario(str(pd_path), ["pd"]).value("pd", "rmse_q")


def test_averaging_over_noise_seeds_and_scenarios(tmp_path):
    """The cost of the start is the mean over seeds × scenarios of each run's IAE, recomputed here
    from single simulations by its definition Σ |q| Δt (two starts, noise that differs per seed)."""
    noisy = PD_TOML + "\n[noise]\nq = 0.05\n"
    paths = [tmp_path / "a.toml", tmp_path / "b.toml"]
    paths[0].write_text(noisy)
    paths[1].write_text(noisy.replace("q = 1.0", "q = 0.5"))
    cost = {"terms": [{"kind": "iae", "signals": ["state.q"]}], "seeds": [0, 1, 2], "scenarios": [str(paths[1])]}
    res = tune("pd", paths[0], budget=4, chains=2, seed=0, cost=cost)
    assert res.settings["seeds"] == [0, 1, 2] and len(res.settings["scenarios"]) == 2
    runs = []
    for path in paths:
        sc = load(path)
        for seed in (0, 1, 2):
            tr = simulate(sc.true_plant(), sc.controller("pd"), sc.setup(), seed)
            runs.append(np.sum(np.abs(tr.signals["state.q"])) * (tr.t[1] - tr.t[0]))
    assert len(set(np.round(runs, 12))) == 6  # every seed and start is its own run
    assert res.initial_cost == pytest.approx(np.mean(runs), rel=1e-9)


def test_user_errors(pd_scenario):
    with pytest.raises(ConfigError, match="unknown tuning method"):
        tune("pd", pd_scenario, method="annealing", budget=2)
    with pytest.raises(ConfigError, match="unknown parameter 'gain'"):
        tune("pd", pd_scenario, budget=2, bounds={"bounds": {"gain": [0, 1]}})
    with pytest.raises(ConfigError, match="chains"):
        tune("pd", pd_scenario, budget=2, chains=0)
    with pytest.raises(ConfigError, match="no signal named"):
        tune("pd", pd_scenario, budget=2, cost={"terms": [{"kind": "ise", "signals": ["zz"]}]})
    with pytest.raises(ConfigError, match="unknown controller"):
        tune("nope", pd_scenario, budget=2)


def test_lahc_with_history_one_never_accepts_a_worse_candidate():
    opt = make_optimizer("lahc", 2, batch=1, seed=0, history_length=1)
    opt.start(np.array([0.5, 0.5]), 1.0)
    X = opt.ask()
    assert not opt.tell(X, np.array([1.5]))["accepted"][0]
    assert opt.tell(opt.ask(), np.array([0.9]))["accepted"][0]


def test_table3_plumbing_on_a_validation_controller(pd_path, tmp_path):
    from fuzzyflight.quadrotor.position.table3 import PAPER as TABLE3_PAPER
    from fuzzyflight.quadrotor.position.table3 import table3

    cost = {"terms": [{"kind": "ise", "signals": ["q"]}]}
    table, results = table3(str(pd_path), ("pd",), budget=6, chains=2, seed=0, cost=cost, out=tmp_path / "t3")
    row = table.iloc[0]
    assert row.controller == "pd" and row.evaluations == 6
    assert row.cost_best == results["pd"].history["cost"].min() < 0.85 * row.cost_start  # measured: 0.77
    assert 0 <= row.iters_to_95 <= 3 and np.isnan(row.rms_paper_m)
    assert (tmp_path / "t3" / "table3.md").read_text().count("| pd |") == 1
    assert (tmp_path / "t3" / "pd" / "best_gains.toml").is_file()
    page = (tmp_path / "t3" / "report.html").read_text()
    assert "Table 3" in page and "<td>pd</td>" in page and page.count("data:image/png;base64,") == 1
    assert TABLE3_PAPER["afflc"]["rms"] == 0.023 and TABLE3_PAPER["smc"]["iters"] == 210

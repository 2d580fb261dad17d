"""Metrics against analytic values; every registered metric kind eagerly, under ``jit`` and under
``vmap`` against an independent NumPy formula; typed options of core and plugin kinds."""

from __future__ import annotations

import jax
import numpy as np
import pytest

from fuzzyflight.core import metrics as M
from fuzzyflight.core import registry
from fuzzyflight.core.errors import ConfigError

t = np.linspace(0.0, 10.0, 10001)


def test_rmse_per_axis_and_combined():
    y = np.stack([np.full_like(t, 3.0), np.full_like(t, 4.0)], axis=-1)
    assert float(M.rmse(t, y[:, 0], 0.0)) == pytest.approx(3.0)
    assert float(M.rmse(t, y, np.zeros_like(y))) == pytest.approx(5.0)
    # window: sin over whole periods has rms 1/sqrt(2)
    assert float(M.rmse(t, np.sin(2 * np.pi * t), 0.0, t_start=2.0, t_end=8.0)) == pytest.approx(2**-0.5, rel=1e-3)


def test_settling_time_first_order_step():
    tau = 0.5
    y = 1.0 - np.exp(-t / tau)
    # |e| = e^{-t/tau} <= 0.02 from t = tau ln 50
    assert float(M.settling_time(t, y, np.ones_like(t), band=0.02)) == pytest.approx(tau * np.log(50), abs=2e-3)
    assert float(M.settling_time(t, y, np.ones_like(t), band=0.1, relative=False)) == pytest.approx(
        tau * np.log(10), abs=2e-3
    )
    assert np.isinf(float(M.settling_time(t, np.zeros_like(t), np.ones_like(t))))


@pytest.mark.parametrize("where", [[], [0], [9], [3, 4, 7], list(range(10))])
def test_index_helpers_against_numpy(where):
    """first_index/last_index/count reduce in float64 (faster to compile); each index is exact."""
    mask = np.zeros(10, dtype=bool)
    mask[where] = True
    idx = np.flatnonzero(mask)
    helpers = (M.first_index, M.last_index, M.count)
    for first, last, count in (helpers, tuple(jax.jit(f) for f in helpers)):  # eagerly and compiled
        assert int(first(mask)) == (idx[0] if idx.size else 0)
        assert int(last(mask)) == (idx[-1] if idx.size else 9)
        assert float(count(mask)) == idx.size
    assert jax.jit(M.first_index)(mask).dtype == np.int64


def test_overshoot_second_order():
    zeta, wn = 0.3, 4.0
    wd = wn * np.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t))
    expected = np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2))
    assert float(M.overshoot(t, y, np.ones_like(t))) == pytest.approx(expected, rel=1e-4)
    # approaching from above: overshoot measured downwards
    assert float(M.overshoot(t, 2 - y, np.ones_like(t))) == pytest.approx(expected, rel=1e-4)
    assert float(M.overshoot(t, 1 - np.exp(-t), np.ones_like(t))) == 0.0


def test_steady_state_error_energy_variation():
    assert float(M.steady_state_error(t, 1.0 + 0.1 * (t > 9), np.ones_like(t), window=0.5)) == pytest.approx(0.1)
    u = np.sin(2 * np.pi * t)
    assert float(M.control_energy(t[:-1], u[:-1])) == pytest.approx(5.0, rel=1e-3)  # ∫ sin² over 10 periods
    assert float(M.total_variation(t, u)) == pytest.approx(40.0, rel=1e-3)  # 4 A per period


def test_ripple_removes_slow_trend():
    u = 100.0 + 2.0 * t + 0.5 * np.sin(2 * np.pi * 20 * t)
    assert 12.5 < float(M.peak_to_peak(t, u, t_start=2, t_end=8)) <= 13.0
    assert float(M.ripple(t, u, window=0.5, t_start=2, t_end=8)) == pytest.approx(1.0, abs=0.02)


def test_saturation_time_and_estimation_error():
    u = 2 * np.sin(2 * np.pi * 0.1 * t)  # |u| > 1 for 2/3 of the time
    assert float(M.saturation_time(t, u, lower=-1.0, upper=1.0)) == pytest.approx(10 * 2 / 3, abs=0.01)
    applied = np.clip(u, -1, 1)
    assert float(M.saturation_time(t, u, u_applied=applied)) == pytest.approx(10 * 2 / 3, abs=0.01)
    assert float(M.estimation_error(t, np.full_like(t, 2.5), np.full_like(t, 2.0))) == pytest.approx(0.5)


def test_evaluate_names_units_and_aggregates(make_scenario):
    from fuzzyflight.core.sim import simulate

    sc = make_scenario(
        controller={"state-feedback": {"K": [[6.0, 3.0]], "u0": [0.0]}},
        metrics=[
            {
                "kind": "rmse",
                "signals": ["state.q", "state.v"],
                "references": ["ref.q", "ref.dq"],
                "aggregate": "norm",
                "aggregate_name": "rmse_2d",
            },
            {"kind": "control_energy", "name": "energy", "signals": ["input.F"]},
            {
                "kind": "peak_to_peak",
                "signals": ["state.q", "state.v"],
                "per_signal": False,
                "aggregate": "max",
                "aggregate_name": "worst_ptp",
            },
        ],
        reference={"kind": "setpoint", "values": {"q": 0.0}, "units": {"q": "m"}},
    )
    tr = simulate(sc.true_plant(), sc.controller("state-feedback"), sc)
    rows = {r.metric: r for r in M.evaluate(tr, sc.spec.metrics)}
    assert set(rows) == {"rmse_q", "rmse_v", "rmse_2d", "energy_F", "worst_ptp"}
    assert rows["rmse_q"].unit == "m" and rows["rmse_v"].unit == "m/s" and rows["energy_F"].unit == "(N)^2·s"
    assert rows["rmse_2d"].value == pytest.approx(np.hypot(rows["rmse_q"].value, rows["rmse_v"].value), rel=1e-12)
    assert rows["worst_ptp"].value == pytest.approx(max(np.ptp(tr["state.q"]), np.ptp(tr["state.v"])))


# -- every kind: eager == jit == vmap == an independent NumPy formula ------------------------------
TS, TE = 0.5, 3.5
TT = np.arange(400) * 0.01  # uniform log grid, dt = 0.01 s


def _win(ts=TS, te=TE):
    return (TT >= ts - 1e-12) & (TT <= te + 1e-12)


def _np_settling(y, r, band, relative):
    m = _win()
    i0, i1 = np.flatnonzero(m)[[0, -1]]
    w = band * abs(r[i1] - y[i0]) if relative else band
    out = np.flatnonzero((np.abs(y - r) > w) & m)
    if out.size == 0:
        return 0.0
    return np.inf if out[-1] == i1 else TT[out[-1] + 1] - TT[i0]


def _np_moving_average(u, window):
    h = int(round(window / (2 * 0.01)))
    return np.array([u[max(k - h, 0) : k + h + 1].mean() for k in range(u.size)])


def _np_rotor_ripple(u, p, transient):
    """Segments between parameter changes, each starting `transient` after its event."""
    events = [TT[i] for i in np.flatnonzero(np.diff(p) != 0) + 1 if TS < TT[i] < TE]
    starts, ends = [TS] + [e + transient for e in events], events + [TE]
    best = -np.inf
    for k, (a, b) in enumerate(zip(starts, ends)):
        last = k == len(ends) - 1
        m = (TT >= a - 1e-12) & ((TT <= b + 1e-12) if last else (TT < b - 1e-12))
        if m.any():
            best = max(best, np.ptp(u[m]))
    return best


def _np_rotor_ripple_hp(u, p, transient, T):
    """RMS of u − MA_T(u) without [event − T/2, event + transient] around every parameter change."""
    hp = u - _np_moving_average(u, T)
    keep = _win().copy()
    for i in np.flatnonzero(np.diff(p) != 0) + 1:
        keep &= ~((TT >= TT[i] - T / 2 - 1e-12) & (TT < TT[i] + transient - 1e-12))
    return np.sqrt(np.mean(hp[keep] ** 2))


def _sat(u, lo, hi):
    return np.sum(((u < lo) | (u > hi)) & _win()) * 0.01


# kind -> (entry options, numpy formula of (y, r, u, u_applied, p))
CASES = {
    "rmse": ({}, lambda y, r, u, ua, p: np.sqrt(np.mean((y - r)[_win()] ** 2))),
    "estimation_error": ({}, lambda y, r, u, ua, p: np.sqrt(np.mean((y - r)[_win()] ** 2))),
    "ise": ({}, lambda y, r, u, ua, p: np.sum((y - r)[_win()] ** 2) * 0.01),
    "iae": ({}, lambda y, r, u, ua, p: np.sum(np.abs(y - r)[_win()]) * 0.01),
    "itae": ({}, lambda y, r, u, ua, p: np.sum(((TT - TS) * np.abs(y - r))[_win()]) * 0.01),
    "settling_time": ({"band": 0.05, "band_relative": False}, lambda y, r, u, ua, p: _np_settling(y, r, 0.05, False)),
    "overshoot": (
        {},
        lambda y, r, u, ua, p: max(0.0, np.max((np.sign(r - y)[np.argmax(_win())] or 1.0) * (y - r)[_win()])),
    ),
    "steady_state_error": ({"window": 0.7}, lambda y, r, u, ua, p: np.mean(np.abs(y - r)[_win(TE - 0.7, TE)])),
    "control_energy": ({}, lambda y, r, u, ua, p: np.sum(u[_win()] ** 2) * 0.01),
    "total_variation": ({}, lambda y, r, u, ua, p: np.sum(np.abs(np.diff(u))[_win()[1:] & _win()[:-1]])),
    "ripple": ({"window": 0.3}, lambda y, r, u, ua, p: np.ptp((u - _np_moving_average(u, 0.3))[_win()])),
    "peak_to_peak": ({}, lambda y, r, u, ua, p: np.ptp(u[_win()])),
    "saturation_time": ({"lower": -0.8, "upper": 0.9}, lambda y, r, u, ua, p: _sat(u, -0.8, 0.9)),
    "rotor_ripple": ({"window": 0.3, "cutoff_window": 0.2}, lambda y, r, u, ua, p: _np_rotor_ripple_hp(u, p, 0.3, 0.2)),
    "rotor_ripple_ptp": ({"window": 0.3}, lambda y, r, u, ua, p: _np_rotor_ripple(u, p, 0.3)),
    "signal_std": ({}, lambda y, r, u, ua, p: np.std(u[_win()])),
    "peak_deviation": ({}, lambda y, r, u, ua, p: np.max(np.abs(y - r)[_win()])),
}


def _signals(seed):
    rng = np.random.default_rng(seed)
    r = np.sin(0.8 * TT) + 0.3
    y = r + (1.0 + 0.2 * seed) * np.exp(-1.5 * TT) * np.cos(6 * TT) + 1e-3 * rng.normal(size=TT.size)
    u = np.cumsum(rng.normal(scale=0.1, size=TT.size)) + 0.2 * np.sign(np.sin(40 * TT + seed))
    p = 2.0 + 2.0 * ((TT >= 1.5) & (TT < 2.5))
    return {"state.q": y, "ref.q": r, "cmd.F": u, "input.F": np.clip(u, -0.8, 0.9), "param.m": p}


UNITS = {"state.q": "m", "ref.q": "m", "cmd.F": "N", "input.F": "N", "param.m": "kg"}


def test_every_registered_kind_has_a_reference_formula():
    assert set(registry.metric_kinds()) - {"abs_quantile"} == set(CASES)  # (abs_quantile: the plugin test's)


@pytest.mark.parametrize("kind", sorted(CASES))
def test_kind_eager_jit_vmap_and_numpy_agree(kind):
    opts, ref = CASES[kind]
    mk = registry.metric_kind(kind)
    entry = dict(kind=kind, signals=["state.q" if mk.tracking else "cmd.F"], t_start=TS, t_end=TE, **opts)
    if mk.tracking:
        entry["references"] = ["ref.q"]
    plan = M.MetricPlan([entry], UNITS)
    runs = [_signals(s) for s in range(3)]
    expected = np.array([ref(d["state.q"], d["ref.q"], d["cmd.F"], d["input.F"], d["param.m"]) for d in runs])
    assert np.all(np.isfinite(expected)) and np.ptp(expected) > 0  # the three runs differ
    eager = np.array([float(plan(TT, d)[0]) for d in runs])
    jitted = np.array([float(jax.jit(plan)(TT, d)[0]) for d in runs])
    vmapped = plan.batch(TT, {k: np.stack([d[k] for d in runs]) for k in runs[0]})[:, 0]
    np.testing.assert_allclose(eager, expected, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(jitted, eager, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(vmapped, eager, rtol=1e-12, atol=1e-14)


def test_saturation_against_the_applied_input_and_per_signal_bounds():
    d = _signals(0)
    plan = M.MetricPlan([{"kind": "saturation_time", "signals": ["cmd.F"], "t_start": TS, "t_end": TE}], UNITS)
    assert plan.needed == ("cmd.F", "input.F")
    assert float(plan(TT, d)[0]) == pytest.approx(_sat(d["cmd.F"], -0.8, 0.9), abs=1e-12)
    two = M.MetricPlan(
        [
            {
                "kind": "saturation_time",
                "signals": ["cmd.F", "state.q"],
                "lower": [-0.8, 0.0],
                "upper": [0.9, 1.0],
                "t_start": TS,
                "t_end": TE,
            }
        ],
        UNITS,
    )
    v = np.asarray(two(TT, d))
    assert v[0] == pytest.approx(_sat(d["cmd.F"], -0.8, 0.9)) and v[1] == pytest.approx(_sat(d["state.q"], 0.0, 1.0))


def test_aggregates_units_and_row_names():
    d = _signals(1)
    plan = M.MetricPlan(
        [
            {
                "kind": "rmse",
                "signals": ["q", "cmd.F"],
                "references": ["ref.q", "ref.q"],
                "aggregate": "norm",
                "aggregate_name": "rmse_all",
            },
            {
                "kind": "control_energy",
                "signals": ["cmd.F", "input.F"],
                "per_signal": False,
                "aggregate": "max",
                "aggregate_name": "worst_energy",
            },
        ],
        UNITS,
    )
    assert plan.names == ("rmse_q", "rmse_F", "rmse_all", "worst_energy")
    assert plan.units == {"rmse_q": "m", "rmse_F": "N", "rmse_all": "m", "worst_energy": "(N)^2·s"}
    v = np.asarray(plan(TT, d))
    e = np.stack([d["state.q"] - d["ref.q"], d["cmd.F"] - d["ref.q"]], -1)
    assert v[2] == pytest.approx(np.sqrt(np.mean(np.sum(e**2, -1))), rel=1e-12)  # the combined RMSE
    assert v[3] == pytest.approx(max(np.sum(d["cmd.F"] ** 2), np.sum(d["input.F"] ** 2)) * 0.01, rel=1e-12)


@pytest.mark.parametrize(
    ("entry", "key", "words"),
    [
        ({"kind": "rmse", "signals": ["q"], "references": ["ref.q"], "window": 1.0}, "metrics.0.window", "unknown key"),
        ({"kind": "ripple", "signals": ["F"], "window": -1.0}, "metrics.0.window", "greater than 0"),
        ({"kind": "rmse", "signals": ["state.q"]}, "metrics.0.references", "needs 'references'"),
        ({"kind": "chattering", "signals": ["state.q"]}, "metrics.0.kind", "unknown metric kind"),
        ({"kind": "peak_to_peak", "signals": ["cmd.F"], "per_signal": False}, "metrics.0", "needs an 'aggregate'"),
    ],
)
def test_typed_options_reject_bad_entries(entry, key, words):
    with pytest.raises(ConfigError) as err:
        M.as_options([entry])
    assert err.value.key == key and words in str(err.value)


def test_unknown_or_ambiguous_signal_names_are_config_errors():
    with pytest.raises(ConfigError, match="ambiguous"):
        M.MetricPlan([{"kind": "peak_to_peak", "signals": ["F"]}], UNITS)  # cmd.F or input.F
    with pytest.raises(ConfigError, match="no signal named 'z'"):
        M.MetricPlan([{"kind": "peak_to_peak", "signals": ["z"]}], UNITS)


def test_plugin_kind_gets_typed_options_in_scenarios(scenario_dict):
    """A plugin registers a kind with its own options model; scenario files validate against it."""
    from typing import Literal

    from pydantic import Field

    from fuzzyflight.core.sim import simulate
    from fuzzyflight.scenarios import from_dict

    class Quantile(M.MetricOptions):
        kind: Literal["abs_quantile"] = "abs_quantile"
        q: float = Field(default=0.5, gt=0, lt=1)

    kinds: dict = {}

    @M.metric_kind("abs_quantile", options=Quantile, into=kinds)
    def _quantile(t, y, r, extra, o):
        return jax.numpy.quantile(jax.numpy.abs(y), o.q)

    registry.load_plugin(lambda reg: [reg.metric(k) for k in kinds.values()])
    entry = {"kind": "abs_quantile", "signals": ["state.q"], "q": 0.9}
    sc = from_dict(scenario_dict(metrics=[entry]))
    assert isinstance(sc.spec.metrics[0], Quantile) and sc.spec.metrics[0].q == 0.9
    tr = simulate(sc.true_plant(), sc.controller("state-feedback"), sc)
    (row,) = M.evaluate(tr, sc.spec.metrics)
    assert row.metric == "abs_quantile_q" and row.value == pytest.approx(np.quantile(np.abs(tr["state.q"]), 0.9))
    with pytest.raises(ConfigError, match="metrics.0.q"):
        from_dict(scenario_dict(metrics=[{**entry, "q": 1.5}]), source="x.toml")

"""Cost terms against hand computations; divergence penalty; cost configuration errors."""

from __future__ import annotations

import numpy as np
import pytest

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.tuning import CostSpec, CostTerm, cost_from_dict, evaluate_cost, load_cost

T = np.arange(0.0, 2.0, 0.1)  # 20 samples, dt = 0.1


def _sig(y, r=None):
    y = np.atleast_2d(y)
    r = np.zeros_like(y) if r is None else np.atleast_2d(r)
    return {"state.q": y, "ref.q": r, "cmd.F": y, "input.F": np.clip(y, -0.5, 0.5)}


def _cost(kind, y, **kw):
    spec = CostSpec(
        terms=(CostTerm(kind=kind, signals=("state.q",) if kind not in ("saturation_time",) else ("cmd.F",), **kw),)
    ).resolved(["state.q", "ref.q", "cmd.F", "input.F"])
    B = np.atleast_2d(y).shape[0]
    c, terms = evaluate_cost(spec, T, _sig(y), np.zeros(B, int), np.full(B, np.nan), 2.0)
    return c, terms


def test_integral_terms_match_the_rectangle_rule():
    rng = np.random.default_rng(3)
    e = rng.normal(size=(3, T.size))
    dt = 0.1
    np.testing.assert_allclose(_cost("ise", e)[0], (e**2).sum(1) * dt, rtol=1e-12)
    np.testing.assert_allclose(_cost("iae", e)[0], np.abs(e).sum(1) * dt, rtol=1e-12)
    np.testing.assert_allclose(_cost("itae", e)[0], (T * np.abs(e)).sum(1) * dt, rtol=1e-12)
    m = T >= 0.5
    np.testing.assert_allclose(_cost("ise", e, t_start=0.5)[0], (e[:, m] ** 2).sum(1) * dt, rtol=1e-12)
    np.testing.assert_allclose(_cost("rmse", e)[0], np.sqrt((e**2).mean(1)), rtol=1e-12)


def test_overshoot_saturation_and_weights():
    y = np.linspace(1.0, -0.3, T.size)  # from +1 towards 0, overshoots to -0.3
    assert _cost("overshoot", y)[0][0] == pytest.approx(0.3)
    # |y| > 0.5 on the samples where input.F (clipped) differs from cmd.F
    sat = (np.abs(y) > 0.5).sum() * 0.1
    assert _cost("saturation_time", y)[0][0] == pytest.approx(sat)
    assert _cost("saturation_time", y, upper=0.0)[0][0] == pytest.approx((y > 0).sum() * 0.1)
    c, terms = _cost("iae", y, weight=3.0)
    assert c[0] == pytest.approx(3.0 * terms[0, 0])


OPTIONS = {
    "settling_time": {"band": 0.3, "band_relative": False},
    "ripple": {"window": 0.5},
    "steady_state_error": {"window": 0.5},
    "saturation_time": {"upper": 0.2},
    "rotor_ripple": {"window": 0.2},
}


@pytest.mark.parametrize(
    "kind",
    sorted(k for k in __import__("fuzzyflight.core.registry").core.registry.metric_kinds() if k != "abs_quantile"),
)
def test_every_cost_term_equals_the_metric_of_the_same_kind(kind):
    """One implementation: a term is its metric kind combined over its signals (sum; norm for RMS kinds)."""
    from fuzzyflight.core import metrics, registry

    rng = np.random.default_rng(7)
    r = 0.2 * np.sin(T) * np.ones((3, 2, 1))
    y = r + np.exp(-2 * T) * (1 + np.cumsum(rng.normal(scale=0.2, size=(3, 2, T.size)), axis=-1))  # 3 runs, q, v
    sig = {
        "state.q": y[:, 0],
        "state.v": y[:, 1],
        "ref.q": r[:, 0],
        "ref.v": r[:, 1],
        "param.m": np.where(T >= 1.0, 3.0, 2.0) * np.ones((3, 1)),
    }
    opts = dict(OPTIONS.get(kind, {}), t_start=0.2)
    names = list(sig)
    spec = CostSpec(terms=(CostTerm(kind, ("q", "v"), weight=2.5, **opts),)).resolved(names)
    c, terms = evaluate_cost(spec, T, sig, np.zeros(3, int), np.full(3, np.nan), 2.0)
    entry = dict(kind=kind, signals=["state.q", "state.v"], **opts)
    if registry.metric_kind(kind).tracking:
        entry["references"] = ["ref.q", "ref.v"]
    per = metrics.MetricPlan([entry], {k: "-" for k in names}).batch(T, sig)  # (3, 2) per-signal metric values
    combined = np.sqrt((per**2).sum(1)) if kind in ("rmse", "estimation_error") else per.sum(1)
    assert np.all(np.isfinite(combined)) and np.ptp(combined) > 0
    np.testing.assert_allclose(terms[:, 0], combined, rtol=1e-12)
    np.testing.assert_allclose(c, 2.5 * combined, rtol=1e-12)


def test_diverged_runs_get_a_finite_penalty_ordered_by_failure_time():
    spec = CostSpec(terms=(CostTerm("ise", ("state.q",)),), divergence_penalty=100.0).resolved(["state.q", "ref.q"])
    y = np.ones((4, T.size))
    y[3] *= 1e6  # completed but huge: capped at the penalty
    status = np.array([0, 1, 2, 0])
    t_fail = np.array([np.nan, 0.5, 1.5, np.nan])
    c, terms = evaluate_cost(spec, T, _sig(y), status, t_fail, 2.0)
    assert np.all(np.isfinite(c)) and np.all(np.isfinite(terms))
    assert c[0] == pytest.approx(2.0)
    assert c[1] == pytest.approx(100.0 * (2 - 0.25)) and c[2] == pytest.approx(100.0 * (2 - 0.75))
    assert c[3] == 100.0 and c[3] < c[2] < c[1]


def test_cost_file_round_trip_and_errors(tmp_path):
    f = tmp_path / "cost.toml"
    f.write_text(
        '[cost]\ndivergence_penalty = 50.0\nseeds = [1, 2]\n[[cost.terms]]\nkind = "itae"\n'
        'signals = ["q"]\nweight = 2.0\n[[cost.terms]]\nkind = "ripple"\nsignals = ["cmd.F"]\nwindow = 0.5\n'
    )
    spec = load_cost(f)
    assert spec.seeds == (1, 2) and spec.divergence_penalty == 50.0
    assert cost_from_dict(spec.to_dict()) == spec
    r = spec.resolved(["state.q", "ref.q", "cmd.F"])
    assert r.terms[0].signals == ("state.q",) and r.terms[0].references == ("ref.q",)
    for bad, match in [
        ({"terms": [{"kind": "ise2", "signals": ["q"]}]}, "unknown cost term kind"),
        ({"terms": [{"kind": "ise", "signals": ["q"], "window": 1.0}]}, "cost.terms.0.window: unknown"),
        ({"terms": [{"kind": "ripple", "signals": ["q"], "window": 0.0}]}, "greater than 0"),
        ({"terms": [{"kind": "ise", "signals": ["q"], "aggregate": "max"}]}, "unknown key"),
        ({"terms": []}, "non-empty"),
        ({"terms": [{"kind": "ise", "signals": ["q"], "wieght": 1}]}, "unknown key"),
        ({"terms": [{"kind": "ise", "signals": ["q"]}], "divergence_penalty": float("inf")}, "finite"),
        ({"terms": [{"kind": "ise", "signals": ["q"], "weight": -1.0}]}, "weight"),
    ]:
        with pytest.raises(ConfigError, match=match):
            cost_from_dict(bad)
    with pytest.raises(ConfigError, match="no signal named 'zz'"):
        CostSpec(terms=(CostTerm("ise", ("zz",)),)).resolved(["state.q", "ref.q"])

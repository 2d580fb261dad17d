"""Gradients of the tuning cost through the closed loop: against central differences, through the
checkpointed scan (same values and gradients as without), bounds, divergence, and Adam/L-BFGS."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.runtime import fast_loop
from fuzzyflight.tuning import ClosedLoopCost, Evaluator, SearchSpace, default_cost, finite_difference_check, tune


def closed_loop_cost(sc, name, seeds=(0,), cost=None, checkpoint=True):
    base = sc.controller(name)
    space = SearchSpace.from_controller(base)
    ev = Evaluator(space, [sc], cost or default_cost(sc), seeds, 1)
    return ClosedLoopCost(space, [r[:5] for r in ev.runs], ev.cost, seeds, checkpoint=checkpoint), ev


def test_pd_gradient_equals_central_differences_and_the_evaluator_cost(pd_scenario):
    cost, ev = closed_loop_cost(pd_scenario, "pd", seeds=(0, 1))
    u0 = cost.space.initial()
    table, value, bad = finite_difference_check(cost, cost.z_from_unit(u0))
    assert not bad
    assert table["rel_error"].max() < 1e-6, table
    # the differentiable cost is the tuner's cost (same metric plan, same seeds)
    c, _, _ = ev(cost.unit_from_z(cost.z_from_unit(u0))[None, :])
    assert value == pytest.approx(float(c[0]), rel=1e-12)


def test_checkpointed_closed_loop_gives_the_same_values_and_gradients(pd_scenario):
    plant = pd_scenario.true_plant()
    setup = pd_scenario.setup(plant)
    ctrl = pd_scenario.controller("pd")
    key = jax.random.key(3)

    def loss(kp, checkpoint):
        out = fast_loop.grouped_closed_loop(
            plant, (dataclasses.replace(ctrl, kp=kp),), setup, key, checkpoint=checkpoint
        )[0]
        return jnp.sum(out["logs"]["x"] ** 2)

    kp = jnp.asarray(1.3)
    v0, g0 = jax.value_and_grad(loss)(kp, False)
    v1, g1 = jax.value_and_grad(loss)(kp, True)
    assert float(v1) == float(v0)
    assert float(g1) == pytest.approx(float(g0), rel=1e-12)
    jaxpr = str(jax.make_jaxpr(lambda k: loss(k, True))(kp))
    assert "checkpoint" in jaxpr or "remat" in jaxpr
    assert "remat" not in str(jax.make_jaxpr(lambda k: loss(k, False))(kp))


def test_gains_stay_inside_their_bounds_through_the_logistic_map(pd_scenario):
    cost, _ = closed_loop_cost(pd_scenario, "pd")
    from fuzzyflight.tuning._grad import _physical

    z = np.array([-40.0, 0.0, 40.0])
    x = np.asarray(_physical(cost.space, jnp.asarray(cost.unit_from_z(z))))
    lo, hi = cost.space.lower, cost.space.upper
    assert np.all(x >= lo) and np.all(x <= hi)
    np.testing.assert_allclose(x[[0, 2]], [lo[0], hi[2]], rtol=1e-12)
    np.testing.assert_allclose(x[1], np.sqrt(lo[1] * hi[1]), rtol=1e-12)  # log scale: geometric midpoint


def test_adam_improves_the_pd_cost_from_its_start(pd_scenario):
    res = tune("pd", pd_scenario, method="adam", budget=15, options={"learning_rate": 0.3})
    assert res.settings["status"] == "completed"
    assert res.best_cost < 0.85 * res.initial_cost
    h = res.history
    assert len(h) == 16 and h["best"].is_monotonic_decreasing
    lo, hi = res.space.lower, res.space.upper
    x = res.space.to_physical(res.best_unit)
    assert np.all(x > lo) and np.all(x < hi)


def test_diverged_steps_are_undone_and_reported(pd_scenario):
    """A huge learning rate throws the gains to the box edges, where the loop leaves its state bounds:
    the step is undone (the best point kept), the step size halved, and every such row is marked."""
    res = tune(
        "pd",
        pd_scenario,
        method="adam",
        budget=6,
        options={"learning_rate": 50.0},
        bounds={"bounds": {"kd": [0.01, 1.0e6]}},
    )
    h = res.history
    assert h["diverged"].any()
    assert res.settings["halvings"] == int(h["diverged"].sum())
    assert np.isfinite(h["cost"]).all() and not h.loc[~h["diverged"], "cost"].ge(1e6).any()
    assert res.best_cost == h.loc[~h["diverged"], "cost"].min()


def test_gradient_options_are_checked(pd_scenario):
    with pytest.raises(ConfigError, match="bad option"):
        tune("pd", pd_scenario, method="adam", budget=1, options={"sigma0": 0.1})
    with pytest.raises(ConfigError, match="learning_rate"):
        tune("pd", pd_scenario, method="adam", budget=1, options={"learning_rate": -1.0})


# -- every registered controller that declares tunable gains -----------------------------------------
def _short(sc, periods: int = 6):
    """``sc`` cut to a few control periods (no events, the rmse metrics only, sensor noise kept)."""
    import copy

    from fuzzyflight.scenarios import from_dict

    d = copy.deepcopy(sc.resolved())
    Tc = d["time"]["control_period"]
    d["time"]["duration"] = periods * Tc
    d["time"]["log_period"] = Tc
    d["events"] = []
    d["metrics"] = [dict(m, t_start=0.0, t_end=None) for m in d["metrics"] if m["kind"] == "rmse"]
    return from_dict(d, source=f"<short {sc.name}>")


def _tunable_controllers():
    from fuzzyflight.core import registry

    return sorted(n for n, c in registry.controllers().items() if any(p.tunable for p in c.parameters().values()))


#: The scenario of a plant's controllers: the quadrotor's is the seed's Table 3 scenario (it starts on
#: the path, with the rotors near hover, away from the Ω ≥ 0 clip).
PLANT_SCENARIO = {"quadrotor-6dof": "quadrotor-payload-onpath"}


def _scenario_of(name):
    from fuzzyflight.core import registry
    from fuzzyflight.scenarios import builtin_names, load

    cls = registry.controller(name)
    if set(cls.plants) & set(PLANT_SCENARIO):
        return load(PLANT_SCENARIO[next(p for p in cls.plants if p in PLANT_SCENARIO)])
    for n in builtin_names():
        sc = load(n)
        if name in sc.spec.controllers:
            return sc
    for n in builtin_names():
        sc = load(n)
        if sc.spec.plant.name in cls.plants:
            return sc
    raise AssertionError(f"no built-in scenario runs {name!r}")


#: Central differences: step in the logistic coordinates, and the relative error allowed per gain
#: (truncation O(step²) ≈ 1e-6; round-off ≈ δJ/step with δJ the relative accuracy of the cost,
#: ≈ 1e-8 for a tracking error that is a small difference of positions of order 1 m).
FD_STEP, FD_TOLERANCE = 1e-3, 1e-3

#: Reverse mode (pd; afflc: fuzzy, adaptive) and forward mode (smpc: its QP solver's while_loop;
#: afsmpc and do-afsmpc add the AUKF and Q-learning around the same QP, and twice the compile time);
#: every registered controller, fahv-afc included (90 s of compile, too much for the suite):
#: ``python benchmarks/tuning.py --fd-check``.
REPRESENTATIVE = ("pd", "afflc", "smpc")


def test_every_representative_is_registered_with_tunable_gains():
    assert set(REPRESENTATIVE) <= set(_tunable_controllers())


def fd_table(name, periods=20):
    sc = _short(_scenario_of(name), periods)
    cost, _ = closed_loop_cost(sc, name)
    table, value, bad = finite_difference_check(cost, cost.z_from_unit(cost.space.initial()), step=FD_STEP)
    return table, value, bad, cost.mode


@pytest.mark.slow
@pytest.mark.parametrize("name", REPRESENTATIVE)
def test_gradient_equals_central_differences_per_gain(name):
    table, value, bad, mode = fd_table(name)
    assert not bad and np.isfinite(value) and value > 0
    assert mode == ("forward" if name == "smpc" else "reverse")
    # the gains the cost depends on: derivative at least 1 % of the largest one (weaker ones are
    # below the differences' round-off)
    size = np.maximum(table["grad"].abs(), table["fd"].abs())
    checked = size >= 1e-2 * size.max()
    assert checked.sum() >= 1 and table.loc[checked, "rel_error"].max() < FD_TOLERANCE, table.to_string()


@pytest.mark.slow
def test_adam_improves_afflc_from_its_defaults_on_the_table3_problem():
    """The seed's Table 3 problem: afflc on the on-path payload scenario (60 s), the Table 3 cost."""
    from fuzzyflight.quadrotor.position.table3 import table3_cost

    res = tune("afflc", "quadrotor-payload-onpath", method="adam", budget=2, cost=table3_cost())
    assert res.settings["status"] == "completed" and not res.history["diverged"].any()
    assert res.best_cost < 0.8 * res.initial_cost  # one step: 0.0457 -> 0.026 (docs/tuning.md)


def test_gains_the_controller_rebuilds_outside_jax_are_refused():
    """lqr designs its state-feedback matrix by a Riccati solve (NumPy) from its Bryson weights when its
    gains change: replacing a weight's leaf would not move the matrix, so the gradient is refused."""
    from fuzzyflight.scenarios import load

    with pytest.raises(ConfigError, match="rebuilds derived fields from x_pos, x_ang"):
        closed_loop_cost(load("quadrotor-payload-onpath"), "lqr")

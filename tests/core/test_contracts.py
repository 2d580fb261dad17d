"""Contract every registered controller (and plant) obeys: jit, vmap, telemetry names,
finite commands, unknown gains rejected, no access to the true plant, a typed state, a batch of
controllers with different gains vmapped like one, and a non-stochastic controller ignoring its
key. Parametrized over the registry, so every plugin's controllers are held to it, the worked
example's plugin (examples/quadrotor_pid) included."""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight.core import registry
from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.signals import names
from fuzzyflight.core.sim import stack
from fuzzyflight.scenarios import builtin_names, load


@functools.cache  # loading every built-in scenario for each of ~25 controllers and 5 tests adds up
def _scenario_for(controller_cls):
    for n in builtin_names():
        sc = load(n)
        if controller_cls.name in sc.spec.controllers:
            return sc
    for n in builtin_names():
        sc = load(n)
        if not controller_cls.plants or sc.spec.plant.name in controller_cls.plants:
            return sc
    raise AssertionError(f"no built-in scenario runs controller {controller_cls.name!r}")


registry.load_plugin(str(Path(__file__).resolve().parents[2] / "examples" / "quadrotor_pid" / "fl_pid.py"))
CONTROLLERS = sorted(registry.controllers())


@pytest.mark.parametrize("name", CONTROLLERS)
def test_controller_contract(name):
    cls = registry.controller(name)
    sc = _scenario_for(cls)
    plant = sc.nominal_plant()
    ctrl = sc.controller(name)
    setup = sc.setup(plant)
    y0 = plant.output(setup.x0)
    r0 = setup.reference(0.0)
    state = _init(ctrl, y0, r0)
    state1, (us, tels) = _steps(ctrl, state, y0, r0, jax.random.key(0))  # steps under jit, in a scan
    u = us[0]
    assert u.shape == (len(plant.input_signals),) and u.dtype == jnp.float64
    assert np.all(np.isfinite(us))
    assert sorted(tels) == sorted(names(cls.telemetry_signals))  # (jit returns dicts with sorted keys)
    assert all(jnp.shape(v) == (len(us),) and np.all(np.isfinite(v)) for v in tels.values())  # a scalar per step
    assert jax.tree.structure(state1) == jax.tree.structure(state)
    # (vmap over measurements, states and gains: test_a_stacked_batch_of_gains_vmaps_like_each_controller)
    # gains are declared parameters; unknown ones are rejected with the accepted list
    with pytest.raises(ConfigError, match="unknown parameter 'no_such_gain'.*accepted"):
        sc.controller(name, no_such_gain=1.0)
    assert all(p.doc for p in cls.parameters().values())


@pytest.mark.parametrize("name", CONTROLLERS)
def test_controller_is_built_from_nominal_plant_only(name):
    """Changing only the true plant leaves the controller's pytree unchanged."""
    cls = registry.controller(name)
    sc = _scenario_for(cls)
    spec = sc.resolved()
    first = next(iter(type(sc.nominal_plant()).parameters()))
    spec["plant"]["true_scale"] = {first: 1.3}
    from fuzzyflight.scenarios import from_dict

    mismatched = from_dict(spec)
    a = jax.tree.leaves(sc.controller(name))
    b = jax.tree.leaves(mismatched.controller(name))
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))
    assert float(getattr(mismatched.true_plant(), first)) != float(getattr(mismatched.nominal_plant(), first))


@pytest.mark.parametrize("name", sorted(registry.plants()))
def test_plant_contract(name):
    cls = registry.plant(name)
    p = cls.from_config()
    x0 = p.initial_state()
    n_u = len(cls.input_signals)
    dx = jax.jit(p.dynamics)(0.0, x0, jnp.zeros(n_u), jnp.zeros(len(cls.disturbance_signals)))
    assert dx.shape == x0.shape == (len(cls.state_signals),)
    assert p.output(x0).shape == (len(cls.output_signals),)
    assert p.saturate(jnp.zeros(n_u)).shape == (n_u,)
    assert all(s.unit for s in cls.state_signals + cls.input_signals + cls.output_signals)
    for k, info in cls.parameters().items():
        assert info.doc, f"{name}.{k} undocumented"


def _first_step_inputs(name):
    cls = registry.controller(name)
    sc = _scenario_for(cls)
    plant = sc.nominal_plant()
    setup = sc.setup(plant)
    return sc, plant.output(setup.x0), setup.reference(0.0)


def _other_gains(ctrl):
    """Different, valid gains: what the tuner would try (a point of the search space), or, for a
    controller with nothing to tune, every declared gain moved by 20 %."""
    from fuzzyflight.tuning import SearchSpace

    info = ctrl.parameters()
    if any(p.tunable for p in info.values()):
        space = SearchSpace.from_controller(ctrl)
        return space.gains(np.full(len(space.dims), 0.3))
    return {k: np.asarray(getattr(ctrl, k)) * 1.2 + 0.1 for k in info}


def _run_steps(ctrl, state, y, r, key, n=4):
    def body(s, k):
        s, u, tel = ctrl.step(s, jnp.asarray(0.0), y, r, k)
        return s, (u, tel)

    return jax.lax.scan(body, state, jax.random.split(key, n))


#: One compiled program per controller type (the controller, its state and the key are arguments),
#: shared by the tests of this module, as the simulator calls them (jitted): a compile of an MPC
#: step takes seconds, an eager MPC init too.
def _init_state(ctrl, y, r):
    return ctrl.init(y, r)


_steps = jax.jit(_run_steps)
_init = jax.jit(_init_state)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_state_is_typed_not_a_dict(name):
    sc, y0, r0 = _first_step_inputs(name)
    state = jax.eval_shape(sc.controller(name).init, y0, r0)  # the state's pytree, nothing computed
    assert state == () or dataclasses.is_dataclass(state), f"{name}: state is a {type(state).__name__}"


@pytest.mark.parametrize("name", CONTROLLERS)
def test_a_stacked_batch_of_gains_vmaps_like_each_controller(name):
    """The tuner's and the simulator's path: controllers with different gains stacked on a leading
    axis, each with its own state and measurement, vmapped like each one alone."""
    sc, y0, r0 = _first_step_inputs(name)
    c0 = sc.controller(name)
    c1 = c0.with_gains(**_other_gains(c0))
    key = jax.random.key(7)
    ys = jnp.stack([y0, y0 * 1.01])
    batch = stack([c0, c1])
    states = jax.jit(jax.vmap(_init_state, in_axes=(0, 0, None)))(batch, ys, r0)
    _, (us, tels) = jax.jit(jax.vmap(_run_steps, in_axes=(0, 0, 0, None, None)))(batch, states, ys, r0, key)
    for i, c in enumerate((c0, c1)):
        _, (u, tel) = _steps(c, _init(c, ys[i], r0), ys[i], r0, key)  # one compilation for both controllers
        np.testing.assert_allclose(us[i], u, rtol=1e-12, atol=1e-12)
        for k in tel:
            np.testing.assert_allclose(tels[k][i], tel[k], rtol=1e-12, atol=1e-12)
    assert not np.allclose(us[0], us[1], rtol=1e-6, atol=0.0), "the gains do not change the command"


@pytest.mark.parametrize("name", [n for n in CONTROLLERS if not registry.controller(n).stochastic])
def test_a_non_stochastic_controller_ignores_its_key(name):
    sc, y0, r0 = _first_step_inputs(name)
    c = sc.controller(name)
    state = _init(c, y0, r0)
    runs = [_steps(c, state, y0, r0, jax.random.key(seed)) for seed in (0, 12345)]
    for a, b in zip(jax.tree.leaves(runs[0]), jax.tree.leaves(runs[1])):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_every_controller_has_a_tree_structure_of_its_own():
    # equal structures would let a jitted closed loop reuse another controller's trace
    seen = {}
    for name in CONTROLLERS:
        cls = registry.controller(name)
        seen[name] = jax.tree.structure(_scenario_for(cls).controller(name))
    for i, a in enumerate(CONTROLLERS):
        for b in CONTROLLERS[i + 1 :]:
            assert seen[a] != seen[b], f"{a} and {b} have equal pytree structures"

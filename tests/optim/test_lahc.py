"""LAHC: acceptance rule by hand, greedy at L = 1, convergence on test functions."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.optim import lahc_accept, lahc_init, lahc_minimize, lahc_propose

B2 = (np.array([-5.0, -5.0]), np.array([5.0, 5.0]))


def test_l1_rejects_every_worse_candidate():
    rng = np.random.default_rng(0)
    for variant in ("2017", "2008"):
        st = lahc_init(np.zeros(2), 1.0, B2, history_length=1, variant=variant)
        cur = 1.0
        for _ in range(200):
            c = float(rng.uniform(0.0, 2.0))
            cand = jnp.asarray(rng.uniform(-5, 5, (1, 2)))
            st2 = lahc_accept(st, cand, jnp.array([c]))
            if c > cur:
                assert float(st2.cost[0]) == cur
                np.testing.assert_array_equal(st2.x, st.x)
            else:
                assert float(st2.cost[0]) == c
                np.testing.assert_array_equal(st2.x, cand)
                cur = c
            st = st2


def test_late_acceptance_by_hand_2017():
    # L = 3, C0 = 10: history [10,10,10].
    st = lahc_init(np.zeros(2), 10.0, B2, history_length=3)
    x = jnp.ones((1, 2))
    st = lahc_accept(st, x, jnp.array([5.0]))  # v=0: 5 < 10 accept, f[0]=5
    assert float(st.cost[0]) == 5.0 and st.history.tolist() == [[5.0, 10.0, 10.0]]
    st = lahc_accept(st, 2 * x, jnp.array([8.0]))  # v=1: 8 < f[1]=10 accept (worse than C)
    assert float(st.cost[0]) == 8.0 and st.history.tolist() == [[5.0, 8.0, 10.0]]
    st = lahc_accept(st, 3 * x, jnp.array([10.0]))  # v=2: 10 < 10 false, 10 <= 8 false: reject
    assert float(st.cost[0]) == 8.0 and st.history.tolist() == [[5.0, 8.0, 8.0]]
    st = lahc_accept(st, 4 * x, jnp.array([6.0]))  # v=0: 6 < 5 no, 6 <= 8 yes accept; f[0]=5 stays
    assert float(st.cost[0]) == 6.0 and st.history.tolist() == [[5.0, 8.0, 8.0]]
    assert float(st.best_cost[0]) == 5.0
    np.testing.assert_array_equal(st.best_x, x)
    assert int(st.n_accepted[0]) == 3 and int(st.iteration) == 4


def test_late_acceptance_by_hand_2008():
    st = lahc_init(np.zeros(2), 10.0, B2, history_length=2, variant="2008")
    x = jnp.ones((1, 2))
    st = lahc_accept(st, x, jnp.array([4.0]))  # v=0 accept, f[0]=4
    st = lahc_accept(st, x, jnp.array([10.0]))  # v=1: 10 <= 10 accept (non-strict), f[1]=10
    assert float(st.cost[0]) == 10.0 and st.history.tolist() == [[4.0, 10.0]]
    st = lahc_accept(st, x, jnp.array([7.0]))  # v=0: 7 <= 4 no, 7 <= 10 yes, f[0]=7 (always overwrite)
    assert st.history.tolist() == [[7.0, 10.0]]


def test_nan_cost_is_rejected_and_proposals_stay_in_box():
    st = lahc_init(np.zeros((4, 2)), np.ones(4), B2, history_length=5, step_fraction=2.0, neighbour="all")
    cand = lahc_propose(st, jax.random.PRNGKey(1))
    assert cand.shape == (4, 2)
    assert np.all(cand >= -5) and np.all(cand <= 5)
    st2 = lahc_accept(st, cand, jnp.array([np.nan, np.inf, 0.5, 2.0]))
    assert st2.cost.tolist()[:3] == [1.0, 1.0, 0.5]
    one = lahc_propose(
        lahc_init(np.zeros((3, 5)), np.ones(3), (-np.ones(5), np.ones(5)), history_length=2), jax.random.PRNGKey(2)
    )
    assert np.all(np.count_nonzero(np.asarray(one), axis=1) <= 1)


@jax.jit
def rosenbrock(X):
    X = jnp.asarray(X)
    return jnp.sum(100.0 * (X[:, 1:] - X[:, :-1] ** 2) ** 2 + (1 - X[:, :-1]) ** 2, axis=1)


@jax.jit
def sphere(X):
    return jnp.sum(jnp.asarray(X) ** 2, axis=1)


@jax.jit
def rastrigin(X):
    X = jnp.asarray(X)
    return 10 * X.shape[1] + jnp.sum(X**2 - 10 * jnp.cos(2 * jnp.pi * X), axis=1)


def test_converges_on_sphere_and_rosenbrock():
    r = lahc_minimize(
        sphere,
        np.full(4, 3.0),
        (-5 * np.ones(4), 5 * np.ones(4)),
        key=0,
        history_length=5,
        n_iter=600,
        step_fraction=0.05,
    )
    assert float(r.cost) < 1e-3
    r = lahc_minimize(
        rosenbrock,
        np.array([-1.5, 2.0]),
        B2,
        key=1,
        history_length=20,
        n_iter=1500,
        n_chains=4,
        step_fraction=0.02,
        neighbour="all",
    )
    np.testing.assert_allclose(r.x, [1.0, 1.0], atol=0.05)
    assert r.best_trace.shape == (1500, 4)
    assert np.all(np.diff(np.asarray(r.best_trace), axis=0) <= 0)
    assert r.n_evaluations == 4 + 4 * 1500


def test_multi_chain_rastrigin_and_unbatched_callable_agree():
    b = (-5.12 * np.ones(2), 5.12 * np.ones(2))
    r = lahc_minimize(
        rastrigin, np.array([3.0, -3.0]), b, key=3, history_length=20, n_iter=800, n_chains=8, step_fraction=0.1
    )
    assert float(r.cost) < 1e-2
    # same seed, same candidates -> same result with a per-row Python cost
    r1 = lahc_minimize(sphere, np.ones(2), b, key=5, n_iter=50, n_chains=3)
    r2 = lahc_minimize(
        lambda x: float(np.sum(np.asarray(x) ** 2)), np.ones(2), b, key=5, n_iter=50, n_chains=3, batched=False
    )
    np.testing.assert_array_equal(r1.state.x, r2.state.x)


def test_early_stop_and_config_errors():
    r = lahc_minimize(sphere, np.zeros(2), B2, n_iter=10_000, history_length=1, min_iter=50, idle_fraction=0.5)
    assert r.best_trace.shape[0] < 10_000
    with pytest.raises(ConfigError, match="history_length"):
        lahc_init(np.zeros(2), 0.0, B2, history_length=0)
    with pytest.raises(ConfigError, match="lower < upper"):
        lahc_init(np.zeros(2), 0.0, (np.ones(2), np.zeros(2)), history_length=3)
    with pytest.raises(ConfigError, match="variant"):
        lahc_init(np.zeros(2), 0.0, B2, history_length=3, variant="x")
    with pytest.raises(ConfigError, match="shape"):
        lahc_init(np.zeros(3), 0.0, B2, history_length=3)

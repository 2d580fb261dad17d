"""Q-learning: hand-computed updates, tie-breaking, ε decay, discretiser."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.optim import discretise, discretiser, q_decay, q_init, q_select, q_update


def test_updates_equal_hand_computation():
    t = q_init(3, 2, alpha=0.3, gamma=0.6)
    t = t.__class__(**{**t.__dict__, "Q": jnp.array([[1.0, 2.0], [0.5, -1.0], [4.0, 3.0]])})
    t1 = q_update(t, 0, 1, 1.5, 2)  # 2 + 0.3 (1.5 + 0.6·4 − 2) = 2.57
    np.testing.assert_allclose(t1.Q[0, 1], 2.57, rtol=1e-15)
    t2 = q_update(t1, 1, 0, -1.0, 0)  # 0.5 + 0.3 (−1 + 0.6·2.57 − 0.5) = 0.5126
    np.testing.assert_allclose(t2.Q[1, 0], 0.5 + 0.3 * (-1.0 + 0.6 * 2.57 - 0.5), rtol=1e-15)
    t3 = q_update(t2, 2, 0, 2.0, 0, terminated=True)  # no bootstrap: 4 + 0.3 (2 − 4) = 3.4
    np.testing.assert_allclose(t3.Q[2, 0], 3.4, rtol=1e-15)
    assert t3.visits.tolist() == [[0, 1], [1, 0], [1, 0]]
    # untouched entries unchanged
    np.testing.assert_array_equal(t3.Q[2, 1], 3.0)


def test_epsilon_greedy_random_ties_and_decay():
    t = q_init(1, 4, epsilon=0.0)
    t = t.__class__(**{**t.__dict__, "Q": jnp.array([[1.0, 5.0, 5.0, 0.0]])})
    keys = jax.random.split(jax.random.PRNGKey(0), 2000)
    acts = np.asarray(jax.jit(jax.vmap(lambda k: q_select(t, 0, k)))(keys))
    assert set(acts.tolist()) == {1, 2}
    assert abs(np.mean(acts == 1) - 0.5) < 0.05
    te = t.__class__(**{**t.__dict__, "epsilon": jnp.asarray(1.0)})
    acts = np.asarray(jax.jit(jax.vmap(lambda k: q_select(te, 0, k)))(keys))
    assert np.all(np.bincount(acts, minlength=4) > 400)
    d = q_init(2, 2, epsilon=0.35, eps_decay=0.997, eps_min=0.02)
    for _ in range(952):
        d = q_decay(d)
    assert float(d.epsilon) > 0.02
    for _ in range(5):
        d = q_decay(d)
    assert float(d.epsilon) == 0.02  # ln(0.02/0.35)/ln(0.997) ≈ 953 steps


def test_discretiser_and_learning_a_chain():
    disc = discretiser([[0.01, 0.03, 0.06], [-0.001, 0.001]])
    assert disc.n_states == 12
    assert int(discretise(disc, jnp.array([0.0, 0.0]))) == 0 * 3 + 1
    assert int(discretise(disc, jnp.array([0.02, -5.0]))) == 1 * 3 + 0
    assert int(discretise(disc, jnp.array([1e9, 1e9]))) == 3 * 3 + 2  # clipped into the outer bins
    assert int(discretise(disc, jnp.array([0.03, 0.001]))) == 2 * 3 + 2  # edges belong to the upper bin
    # 5-state chain, reward 1 at the right end: greedy policy learns "right" everywhere
    t = q_init(5, 2, alpha=0.5, gamma=0.9, epsilon=0.3)

    def episode(carry, key):
        t = carry

        def step(c, k):
            t, s = c
            a = q_select(t, s, k)
            s2 = jnp.clip(s + 2 * a - 1, 0, 4)
            r = (s2 == 4).astype(jnp.float64)
            t = q_update(t, s, a, r, s2, terminated=s2 == 4)
            return (t, jnp.where(s2 == 4, 0, s2)), None

        (t, _), _ = jax.lax.scan(step, (t, jnp.int32(0)), jax.random.split(key, 30))
        return t, None

    t, _ = jax.lax.scan(episode, t, jax.random.split(jax.random.PRNGKey(1), 60))
    assert np.all(np.argmax(np.asarray(t.Q)[:4], axis=1) == 1)
    np.testing.assert_allclose(t.Q[3, 1], 1.0, atol=1e-6)


def test_config_errors():
    with pytest.raises(ConfigError, match="alpha"):
        q_init(3, 2, alpha=0.0)
    with pytest.raises(ConfigError, match="strictly increasing"):
        discretiser([[0.1, 0.05]])


def test_epsilon_greedy_distribution_with_ties():
    """One uniform pair per selection: P(a) = ε/n + (1 − ε)/n* for each of the n* maximisers,
    ε/n for the others (binomial 5σ bands over 40000 draws)."""
    t = q_init(1, 4, epsilon=0.4)
    t = t.__class__(**{**t.__dict__, "Q": jnp.array([[0.0, 1.0, 1.0, 0.5]])})
    n = 40000
    acts = np.asarray(jax.jit(jax.vmap(lambda k: q_select(t, 0, k)))(jax.random.split(jax.random.key(3), n)))
    p = np.array([0.1, 0.4, 0.4, 0.1])
    freq = np.bincount(acts, minlength=4) / n
    assert np.all(np.abs(freq - p) < 5 * np.sqrt(p * (1 - p) / n))


def test_q_select_draws_exactly_what_choice_and_randint_draw():
    """q_select (its Threefry written out) equals the plain jax.random.choice/randint
    formulation bit for bit (same key → same action), with ties, several ε and action counts."""
    from fuzzyflight.optim._qlearning import _q_select_reference

    keys = jax.random.split(jax.random.key(11), 5000)
    for eps, Q in (
        (0.0, [[0.0, 1.0, 1.0], [2.0, 2.0, 2.0]]),
        (0.4, [[0.0, 1.0, 1.0, 0.5]]),
        (1.0, [[1.0, 1, 1, 1, 1, 1, 0]]),
    ):
        t = q_init(len(Q), len(Q[0]), epsilon=eps)
        t = t.__class__(**{**t.__dict__, "Q": jnp.array(Q)})
        for s in range(len(Q)):
            a = np.asarray(jax.jit(jax.vmap(lambda k: q_select(t, s, k)))(keys))
            b = np.asarray(jax.jit(jax.vmap(lambda k: _q_select_reference(t, s, k)))(keys))
            np.testing.assert_array_equal(a, b)
            assert len(set(a.tolist())) > 1

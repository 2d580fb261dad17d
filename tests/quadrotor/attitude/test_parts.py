"""Parts of the seed-001 controllers checked on their own: the disturbance observer on a
constant disturbance, and the Q-learning table against a hand computation."""

import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.optim import discretiser, q_init
from fuzzyflight.quadrotor.attitude import _parts as parts
from fuzzyflight.quadrotor.attitude import rk4_flow, ts_model

J = jnp.array([0.029, 0.029, 0.055])
TS = 0.2


def test_disturbance_observer_converges_to_a_constant_disturbance():
    ell = 0.4
    obs = parts.DiscreteObserver(ell=jnp.asarray(ell))
    model = ts_model(J, TS, float(np.pi / 8))
    d = jnp.array([0.05, -0.03, 0.02])
    x = jnp.array([0.1, -0.05, 0.2, 0.0, 0.0, 0.0])
    st = obs.init()
    fx = lambda x, tau: rk4_flow(x, tau, J, TS)  # noqa: E731

    def one(carry, _):
        st, x, x_pred = carry  # x_pred = f(x(k−1), u(k−1) + d̂(k−1)), the filter's prediction
        d_hat = obs.estimate(st, x, x_pred)
        u = -d_hat  # compensation keeps the state near rest
        _, B, _ = model.blended(x)
        st = obs.advance(st, B, d_hat)
        return (st, fx(x, u + d), fx(x, u + d_hat)), jnp.max(jnp.abs(d - d_hat))

    _, errs = jax.jit(lambda c: jax.lax.scan(one, c, None, length=40))((st, x, x))
    errs = np.asarray(errs)
    # e(k) = (1 − ℓ) e(k−1): geometric decay from the second sample on, to round-off
    bound = np.max(np.abs(d)) * (1 - ell) ** (np.arange(40) - 1.0)
    assert np.all(errs[1:] <= 1.05 * bound[1:] + 1e-9)
    assert errs[-1] < 1e-7


def test_q_learning_update_matches_hand_computation():
    alpha, gamma, beta = 0.3, 0.6, 0.5
    e_n = 0.05  # error scale: the bins below are 0.01, 0.03, 0.06 and ±0.002 rad
    disc = discretiser([[0.2, 0.6, 1.2], [-0.04, 0.04]])
    table = q_init(disc.n_states, 3, alpha=alpha, gamma=gamma, epsilon=0.0, eps_decay=1.0, eps_min=0.0)
    rw = parts.RewardWeights(
        w1=jnp.asarray(1.0),
        w2=jnp.asarray(0.1),
        w3=jnp.asarray(0.5),
        c_v=jnp.asarray(1.0),
        c_p=jnp.asarray(0.5),
        tol=jnp.asarray(0.4),
        e_n=jnp.asarray(e_n),
        du_n=jnp.asarray(0.709),
    )
    agent = parts.QLearnedWeight(
        W0=jnp.asarray(2.0),
        beta=jnp.asarray(beta),
        W_min=jnp.asarray(0.5),
        W_max=jnp.asarray(20.0),
        reward=rw,
        disc=disc,
        table0=table,
    )
    episode = [  # (error vector [rad], last Δu [N·m])
        (np.array([0.05, 0.0, 0.0]), np.array([0.2, 0.0, 0.0])),
        (np.array([0.0, 0.02, 0.0]), np.array([0.1, 0.1, 0.0])),
        (np.array([0.0, 0.0, 0.005]), np.array([0.0, 0.0, 0.05])),
        (np.array([0.04, 0.0, 0.0]), np.array([0.3, 0.0, 0.0])),
    ]
    st = agent.init()
    step = jax.jit(agent.step)
    Q = np.zeros((12, 3))
    W = 2.0
    prev = None
    for k, (e, du) in enumerate(episode):
        st, W_new = step(st, jnp.asarray(e), jnp.asarray(du), jax.random.key(k))
        en = float(np.linalg.norm(e))
        # hand computation: bins of ‖e‖ and of δ = ‖e_k‖ − ‖e_{k−1}‖ (row-major state index)
        e_prev = en if prev is None else prev[2]
        s = int(np.searchsorted([0.01, 0.03, 0.06], en, side="right")) * 3 + int(
            np.searchsorted([-0.002, 0.002], en - e_prev, side="right")
        )
        if prev is not None:
            s0, a0, _, du_prev = prev
            # volatility: the change of Δu since the last step
            r = (
                -((en / 0.05) ** 2)
                - 0.1 * np.sum((du / 0.709) ** 2)
                + 0.5 * (e_prev - en) / 0.05
                - 1.0 * np.sum(((du - du_prev) / 0.709) ** 2)
                + 0.5 * (en < 0.4 * e_n)
            )
            Q[s0, a0] += alpha * (r + gamma * Q[s].max() - Q[s0, a0])
        a = int(st.a_prev)
        assert int(st.s_prev) == s
        assert Q[s, a] == Q[s].max()  # ε = 0: greedy
        W = float(np.clip(W + (a - 1) * beta, 0.5, 20.0))
        assert float(W_new) == W
        prev = (s, a, en, du)
    np.testing.assert_allclose(np.asarray(st.table.Q), Q, atol=1e-15)
    assert np.count_nonzero(Q) >= 3

"""The 4th-order Wang–Shirinzadeh differentiator of ``fahv-afc`` on this plant's signals: the
flight-path angle of the flexible vehicle under a smooth elevator input, with the true γ̇, γ̈
from the plant's own equations (forward-mode derivative along the trajectory)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.estimation import ft_diff_init, ft_diff_step, ft_differentiator
from fuzzyflight.hypersonic import FAHV, trim
from fuzzyflight.hypersonic._controllers import _AFCBase

DEG = np.pi / 180


def _plant_gamma(T=6.0, dt=0.001):
    p = FAHV.from_config("flexible")
    tr = trim(p)
    w, A = 1.5, 0.3 * DEG

    def u(t):
        return jnp.stack([tr.Phi + 0.0 * t, tr.delta_e + A * jnp.sin(w * t)])

    def du(t):
        return jnp.stack([0.0 * t, A * w * jnp.cos(w * t)])

    f = lambda t, x: p.dynamics(t, x, u(t), jnp.zeros(0))  # noqa: E731

    def gdot(t, x):
        return f(t, x)[2]

    def step(x, k):
        t = k * dt
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        g1 = gdot(t, x)
        g2 = jax.jvp(lambda tt, xx: gdot(tt, xx), (t, x), (1.0, f(t, x)))[1]
        return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), jnp.stack([x[2], g1, g2])

    n = int(round(T / dt))
    _, out = jax.jit(lambda x0: jax.lax.scan(step, x0, jnp.arange(n, dtype=float)))(jnp.asarray(tr.state))
    return dt, np.asarray(out)


def test_differentiator_tracks_gamma_derivatives_of_the_plant():
    dt, sig = _plant_gamma()
    n_sub = 10  # the controller samples every 10 plant steps (control period 0.01 s)
    g = sig[::n_sub]
    d = ft_differentiator(
        (1.0, 4.0, 6.0, 4.0), eps=_AFCBase.diff_eps, alpha=_AFCBase.diff_alpha, substeps=_AFCBase.diff_substeps
    )
    x0 = ft_diff_init(d, g[0, 0])
    step = jax.jit(lambda x, v: ft_diff_step(d, x, v, dt * n_sub))
    xs = []
    x = x0
    for v in g[:, 0]:
        x = step(x, v)
        xs.append(np.asarray(x))
    xs = np.array(xs)
    m = np.arange(len(g)) * dt * n_sub > 2.0  # after the differentiator's transient
    amp1, amp2 = np.max(np.abs(g[m, 1])), np.max(np.abs(g[m, 2]))
    err1 = np.max(np.abs(xs[m, 1] - g[m, 1])) / amp1
    err2 = np.max(np.abs(xs[m, 2] - g[m, 2])) / amp2
    assert amp1 > 1e-4  # a real signal, not a flat line
    # linear-limit lag at the 1.5 rad/s input: 4·atan(1.5ε) ≈ 0.24 rad of phase; the error stays below that
    assert err1 < 0.15, err1
    assert err2 < 0.5, err2
    # a 4x slower differentiator is clearly worse on γ̇ (the check can fail)
    slow = ft_differentiator((1.0, 4.0, 6.0, 4.0), eps=4 * _AFCBase.diff_eps, alpha=1.0, substeps=2)
    x = ft_diff_init(slow, g[0, 0])
    xs2 = []
    st2 = jax.jit(lambda x, v: ft_diff_step(slow, x, v, dt * n_sub))
    for v in g[:, 0]:
        x = st2(x, v)
        xs2.append(np.asarray(x))
    err_slow = np.max(np.abs(np.array(xs2)[m, 1] - g[m, 1])) / amp1
    assert err_slow > 2 * err1

"""Benchmark data for fitting fuzzy systems: the Mackey–Glass chaotic time series.

Mackey & Glass (1977) delay-differential equation, as used by Jang (1993, §V.D)::

    dx/dt = β x(t − τ) / (1 + x(t − τ)^n) − γ x(t),   β = 0.2, γ = 0.1, n = 10, τ = 17,
    x(0) = 1.2,  x(t) = 0 for t < 0.

Integration: classical RK4 with a fixed step ``h`` that divides τ (default 0.1, Jang's step). The
delayed state at the grid points is the stored solution; at the half steps RK4's middle stages
need, it is the cubic Hermite interpolant of the two neighbouring grid points from their values
and one-sided derivatives (x_m = (x_a + x_b)/2 + h (f_a⁺ − f_b⁻)/8, fourth-order accurate; the
solution's derivative jumps at t = τ, 2τ, …, which are grid points), and the zero history is
taken left-continuous at t = 0, so no step straddles a discontinuity and the scheme keeps RK4's
order for the delayed term.
"""

from __future__ import annotations

import math

import numpy as np

from fuzzyflight.core.errors import ConfigError

__all__ = ["mackey_glass", "mackey_glass_dataset"]


def mackey_glass(
    t_end: float = 1200.0,
    *,
    tau: float = 17.0,
    h: float = 0.1,
    x0: float = 1.2,
    beta: float = 0.2,
    gamma: float = 0.1,
    n: float = 10.0,
) -> tuple[np.ndarray, np.ndarray]:
    """The Mackey–Glass series on ``t = 0, h, …, t_end``.

    Returns
    -------
    t, x : float64 (K + 1,)
    """
    m = tau / h
    if not (h > 0 and tau > 0 and abs(m - round(m)) < 1e-9):
        raise ConfigError(f"the step h must divide the delay tau (tau/h integer), got tau={tau}, h={h}")
    if not t_end > 0:
        raise ConfigError(f"t_end must be > 0, got {t_end}")
    m = int(round(m))
    K = int(math.ceil(t_end / h - 1e-9))
    x = np.zeros(K + 1)
    d_right = np.zeros(K + 1)  # dx/dt just after grid point k (x has kinks at t = τ, 2τ, … on the grid)
    d_left = np.zeros(K + 1)  # dx/dt just before grid point k
    x[0] = x0

    def g(xd):
        return beta * xd / (1.0 + xd**n)

    for k in range(K):
        j = k - m  # the step's delayed interval is [t_j, t_j+1]
        if j < 0:  # inside the zero history (left-continuous at t = 0)
            xa = xm = xb = 0.0
        else:
            xa, xb = x[j], x[j + 1]
            xm = 0.5 * (xa + xb) + h * (d_right[j] - d_left[j + 1]) / 8.0
        da, dm, db = g(xa), g(xm), g(xb)
        xk = x[k]
        k1 = da - gamma * xk
        k2 = dm - gamma * (xk + 0.5 * h * k1)
        k3 = dm - gamma * (xk + 0.5 * h * k2)
        k4 = db - gamma * (xk + h * k3)
        d_right[k] = k1
        x[k + 1] = xk + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        d_left[k + 1] = db - gamma * x[k + 1]
    return np.arange(K + 1) * h, x


def mackey_glass_dataset(
    *,
    t0: float = 118.0,
    n: int = 1000,
    lags: tuple[float, ...] = (18.0, 12.0, 6.0, 0.0),
    horizon: float = 6.0,
    h: float = 0.1,
    tau: float = 17.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Jang's (1993) prediction pairs: inputs ``[x(t−18), x(t−12), x(t−6), x(t)]``, target ``x(t+6)``
    for ``t = t0, t0 + 1, …, t0 + n − 1`` (Jang: t0 = 118, n = 1000; the first 500 train, the rest check).

    Returns
    -------
    X : float64 (n, len(lags))
    y : float64 (n,)
    """
    t_last = t0 + n - 1 + horizon
    if t0 - max(lags) < 0:
        raise ConfigError(f"t0 - max(lags) must be >= 0, got {t0 - max(lags)}")
    t, x = mackey_glass(t_last, tau=tau, h=h)
    step = int(round(1.0 / h))
    if abs(step * h - 1.0) > 1e-9:
        raise ConfigError(f"h must divide 1 (samples one time unit apart), got {h}")

    def at(times):
        idx = np.rint(np.asarray(times) / h).astype(int)
        return x[idx]

    ts = t0 + np.arange(n, dtype=float)
    X = np.stack([at(ts - lag) for lag in lags], axis=-1)
    return X, at(ts + horizon)

"""The physical floor of the off-path whole-run RMS of seed 000's scenarios.

The vehicle starts at rest at the origin, 1.41 m from the helix. Whatever the controller, its
centre of mass is a point mass whose acceleration obeys ``‖a + g ẑ‖ ≤ U1_max/m`` with
``U1_max = 4 b Ω_max²`` (every rotor at its limit, the thrust pointed anywhere: attitude dynamics
relaxed away, U1 ≥ 0 included). Minimising the tracking ISE of that relaxed problem over the
first ``horizon`` seconds (and counting zero error afterwards) is a convex problem (quadratic cost,
a ball per time step); its optimum lower-bounds the ISE of every controller, so
``√(ISE_min / T)`` lower-bounds the whole-run RMS over a run of ``T`` seconds. Solved by
projected gradient descent with Nesterov momentum (FISTA) on the log grid.
"""

from __future__ import annotations

import numpy as np


def startup_floor(
    *,
    m: float = 2.0,
    g: float = 9.81,
    b: float = 3.13e-5,
    omega_max: float = 800.0,
    radius: float = 1.0,
    omega: float = 0.3,
    z0: float = 1.0,
    climb_rate: float = 0.05,
    horizon: float = 4.0,
    dt: float = 0.01,
    duration: float = 60.0,
    iters: int = 3000,
) -> dict:
    """``{"ise": ISE_min [m²·s], "rms": √(ISE_min/duration) [m], "a_max": U1_max/m [m/s²]}``."""
    n = int(round(horizon / dt))
    t = dt * np.arange(1, n + 1)
    ref = np.stack([radius * np.cos(omega * t), radius * np.sin(omega * t), z0 + climb_rate * t], axis=1)
    k = np.arange(n)
    # p_k = Σ_{j<k} dt² (k − j − ½) a_j  (exact for piecewise-constant acceleration from rest)
    M = np.where(k[:, None] >= k[None, :], dt * dt * (k[:, None] - k[None, :] + 0.5), 0.0)
    a_max = 4.0 * b * omega_max**2 / m
    grav = np.array([0.0, 0.0, g])

    def project(a):
        f = a + grav
        nf = np.linalg.norm(f, axis=1, keepdims=True)
        return np.where(nf > a_max, f * (a_max / np.maximum(nf, 1e-12)), f) - grav

    L = 2.0 * dt * np.linalg.norm(M, 2) ** 2
    a = project(np.zeros((n, 3)))
    y, tk = a.copy(), 1.0
    for _ in range(iters):
        grad = 2.0 * dt * M.T @ (M @ y - ref)
        a_new = project(y - grad / L)
        tk1 = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * tk * tk))
        y = a_new + ((tk - 1.0) / tk1) * (a_new - a)
        a, tk = a_new, tk1
    e = M @ a - ref
    ise = float(dt * np.sum(e * e))
    # the sample at t = 0 (error 1.41 m) lies before the first grid point: add its rectangle
    ise += dt * float(radius**2 + z0**2)
    return dict(ise=ise, rms=float(np.sqrt(ise / duration)), a_max=float(a_max))

"""Fixed-step integrators of ``dx/dt = f(t, x)``: the one RK4 and the one Euler step of the project."""

from __future__ import annotations

__all__ = ["rk4_step", "euler_step", "INTEGRATORS"]


# -- integrators ------------------------------------------------------------------------
def rk4_step(f, t, x, h):
    """Classical fourth-order Runge–Kutta step of ``dx/dt = f(t, x)`` with step ``h``."""
    k1 = f(t, x)
    k2 = f(t + 0.5 * h, x + 0.5 * h * k1)
    k3 = f(t + 0.5 * h, x + 0.5 * h * k2)
    k4 = f(t + h, x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def euler_step(f, t, x, h):
    """Explicit Euler step of ``dx/dt = f(t, x)`` with step ``h``."""
    return x + h * f(t, x)


INTEGRATORS = {"rk4": rk4_step, "euler": euler_step}

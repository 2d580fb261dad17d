"""A controller of your own, added to an existing scenario: PID on the damped oscillator.

    python examples/custom_controller.py

The built-in scenario ``oscillator-regulation`` regulates a mass-spring-damper to q = 0.5 m with
``state-feedback`` (u = u0 − K (y − y_ref), whose feed-forward u0 = k q_ref holds the spring). The
``oscillator-pid`` controller below replaces the feed-forward by integral action::

    I ← I + T (q − q_ref),     u = u0 − k_p (q − q_ref) − k_d q̇ − k_i I

It is registered from this script (``ff.load_plugin`` with a ``register`` function), run on the
unchanged scenario next to ``state-feedback``, and given its gains as a run's gains are given. With
``k_i = 0`` and u0 = k q_ref it is exactly ``state-feedback``; without the feed-forward and without
integral action it leaves the offset (k q_ref)/(k + k_p) that the integral term removes.
"""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp

import fuzzyflight as ff
from fuzzyflight.experiments import run_scenario


@ff.pytree_dataclass
class PID(ff.Controller):
    """PID on the position of a one-degree-of-freedom plant with outputs (q, v)."""

    name: ClassVar[str] = "oscillator-pid"
    description: ClassVar[str] = "u = u0 - kp (q - q_ref) - kd v - ki ∫(q - q_ref) dt"
    plants: ClassVar[tuple[str, ...]] = ("damped-oscillator",)
    reference_signals: ClassVar[tuple[str, ...]] = ("q",)
    telemetry_signals: ClassVar[tuple] = (ff.Signal("integral", "m·s", "∫ (q − q_ref) dt"),)
    kp: jnp.ndarray = ff.param(20.0, unit="N/m", doc="proportional gain k_p", bounds=(0.0, 1e4), tunable=True)
    kd: jnp.ndarray = ff.param(6.0, unit="N·s/m", doc="derivative gain k_d", bounds=(0.0, 1e4), tunable=True)
    ki: jnp.ndarray = ff.param(10.0, unit="N/(m·s)", doc="integral gain k_i", bounds=(0.0, 1e4), tunable=True)
    u0: jnp.ndarray = ff.param(0.0, unit="N", doc="feed-forward force u0", bounds=(-1e4, 1e4))
    dt: float = ff.static(0.01)

    @classmethod
    def create(cls, plant, control_period, **gains):
        return cls(dt=float(control_period), **{k: jnp.asarray(v, dtype=float) for k, v in gains.items()})

    def init(self, y0, r0):
        return jnp.zeros(())  # ∫ (q − q_ref) dt [m·s]

    def step(self, integral, t, y, r, key):
        e = y[0] - r["q"]
        integral = integral + self.dt * e
        u = self.u0 - self.kp * e - self.kd * y[1] - self.ki * integral
        return integral, jnp.atleast_1d(u), {"integral": integral}


def register(reg) -> None:
    reg.controller(PID)


def main(gains: dict | None = None, duration: float | None = None):
    """Run ``oscillator-regulation`` for ``state-feedback`` and ``oscillator-pid`` (``gains``: its gains)."""
    ff.load_plugin(register)
    sc = ff.load_scenario("oscillator-regulation")
    if duration is not None:
        from fuzzyflight.scenarios import from_dict

        d = sc.resolved()
        d["time"]["duration"] = duration
        sc = from_dict(d, source="oscillator-regulation (shortened)")
    res = run_scenario(sc, ["state-feedback", "oscillator-pid"], gains={"oscillator-pid": gains or {}}, noise_seeds=0)
    print(res.metrics_wide().to_string(index=False))
    return res


if __name__ == "__main__":
    main()

"""A user's own quadrotor controller, kept outside fuzzyflight and loaded as a plugin.

``fl-pid``: feedback linearization in every inner loop (as ``fl-nominal``), but the altitude channel
gets integral action instead of a mass estimate::

    I ← I + T e_z                                       (∫ e_z dt, the channel's state [m·s])
    w = g + z̈_d + k_dz ė_z + k_pz e_z + k_iz I,          U1 = m̄ w / (cφ cθ)

With the nominal mass m̄ and a true mass m, the closed loop is e⃛ + k_dz ë + k_pz ė + k_iz e = 0
(ideal FL), stable for k_iz < k_pz k_dz (Routh), and a payload leaves no steady altitude error
(``fl-nominal`` keeps e_z = g (m − m̄)/(m̄ k_pz) instead). Everything else (outer x/y sliding mode,
attitude-command filter, rotor allocation, telemetry) is the quadrotor package's
``QuadController``; the class only fills its three hooks and composes the gain mixins.

Run and tune it (from this folder)::

    fuzzyflight --plugin fl_pid run payload-short.toml --out results/fl-pid
    fuzzyflight --plugin fl_pid tune fl-pid --scenario payload-short.toml --bounds bounds.toml --budget 40
"""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp

from fuzzyflight import param, pytree_dataclass
from fuzzyflight.quadrotor.position import FLGains, OuterGains, QuadBase, QuadController, fl_altitude, fl_attitude_accel


@pytree_dataclass
class FLPID(QuadController, QuadBase, OuterGains, FLGains):
    """Feedback linearization with PID altitude (integral action, nominal mass)."""

    name: ClassVar[str] = "fl-pid"
    description: ClassVar[str] = "feedback linearization, PID altitude (integral action instead of adaptation)"
    ki_z: jnp.ndarray = param(
        5.0,
        unit="1/s^3",
        doc="altitude integral gain k_iz (stable for k_iz < k_pz k_dz)",
        bounds=(0.0, 1e4),
        tunable=True,
        scale="log",
        tune_bounds=(0.1, 50.0),
    )

    def altitude_init(self):
        return jnp.zeros(())  # ∫ e_z dt [m·s]

    def altitude_law(self, integral, e, de, acc_ref, phi, theta):
        p = self.nominal
        integral = integral + self.dt * e
        U1, _ = fl_altitude(self.kp_z, self.kd_z, e, de, acc_ref + self.ki_z * integral, phi, theta, p.m, p.g)
        zero = 0.0 * U1  # no γ, no Z: this controller does not adapt
        return U1, p.m + zero, integral, zero, zero

    def attitude_law(self, e, de, acc):
        kp = jnp.stack([self.kp_att, self.kp_att, self.kp_psi])
        kd = jnp.stack([self.kd_att, self.kd_att, self.kd_psi])
        return fl_attitude_accel(kp, kd, e, de, acc)


def register(reg):
    """Plugin hook (``fuzzyflight --plugin fl_pid``, or ``FUZZYFLIGHT_PLUGINS=fl_pid``)."""
    reg.controller(FLPID)

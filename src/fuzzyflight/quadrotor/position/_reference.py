"""The seed-000 reference path (a helix), with exact derivatives from :class:`~fuzzyflight.core.reference.Reference`."""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp

from fuzzyflight.core.params import param
from fuzzyflight.core.pytree import pytree_dataclass, static
from fuzzyflight.core.reference import Reference
from fuzzyflight.core.signals import Signal


@pytree_dataclass
class Helix(Reference):
    """Helical path ``x = R cos ωt``, ``y = R sin ωt``, ``z = z0 + v_z t``, ``ψ = ψ0``.

    With zero initial conditions the vehicle starts off the path at ``(0, 0, 0)``,
    so the start is step-like and yields a settling time and an overshoot
    (reference sheet ``quadrotor.md`` §2.7).
    """

    kind: ClassVar[str] = "helix"
    description: ClassVar[str] = "helical path (x, y, z, psi)"
    radius: jnp.ndarray = param(1.0, unit="m", doc="helix radius R", bounds=(0.0, 1e3))
    omega: jnp.ndarray = param(0.3, unit="rad/s", doc="angular rate ω", bounds=(-1e2, 1e2))
    z0: jnp.ndarray = param(1.0, unit="m", doc="initial altitude", bounds=(-1e4, 1e4))
    climb_rate: jnp.ndarray = param(0.05, unit="m/s", doc="vertical speed v_z", bounds=(-1e2, 1e2))
    psi0: jnp.ndarray = param(0.0, unit="rad", doc="constant yaw", bounds=(-10.0, 10.0))
    order: int = static(4)

    def base_signals(self) -> tuple[Signal, ...]:
        return (Signal("x", "m"), Signal("y", "m"), Signal("z", "m"), Signal("psi", "rad"))

    def base(self, t: jnp.ndarray) -> jnp.ndarray:
        wt = self.omega * t
        return jnp.stack(
            [
                self.radius * jnp.cos(wt),
                self.radius * jnp.sin(wt),
                self.z0 + self.climb_rate * t,
                self.psi0 + 0.0 * t,
            ]
        )

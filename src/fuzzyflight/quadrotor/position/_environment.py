"""Robustness models of the quadrotor benchmark: wind (constant field, 1-cosine gusts, Dryden
turbulence) as a force on the airframe, and a bounded input delay. See ``docs/benchmark.md``.

Wind force (linear drag of the relative air velocity, the vehicle's own airspeed term omitted
because the plant has no aerodynamic damping; ``docs/assumptions.md``)::

    F_w(t) = k_D v_w(t),   v_w = v_mean + Σ_gusts (A/2)(1 − cos(π (t − t0)/d)) on [t0, t0 + 2d] + v_turb(t)

Dryden turbulence, MIL-F-8785C (§3.7.2, low altitude, h < 1000 ft): forming filters driven by unit
white noise, in the time domain at the mean wind speed V (Taylor's frozen turbulence)::

    H_u(s) = σ_u √(2 L_u/(π V)) / (1 + (L_u/V) s)
    H_v(s) = σ_v √(L_v/(π V)) (1 + √3 (L_v/V) s) / (1 + (L_v/V) s)²      (w: the same with L_w, σ_w)
    L_w = h,  L_u = L_v = h / (0.177 + 0.000823 h)^1.2,  σ_w = 0.1 W20,
    σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4           (h, L in ft)

each discretised exactly for the sample period T (Van Loan 1978: ``x⁺ = e^{AT} x + w``,
``w ~ N(0, ∫₀ᵀ e^{Aτ}BBᵀe^{Aᵀτ} dτ)``), started from its stationary distribution, and linearly
interpolated between samples. The wind's force is a dynamics disturbance of the run
(:func:`wind_channels`: the plant's ``F_x``, ``F_y``, ``F_z`` channels), so the simulated plant
is the seed's quadrotor itself. Input delay: the controller's command reaches the rotors ``n``
control periods later (:class:`Delayed`).
"""

from __future__ import annotations

import math
from typing import Any

import jax.numpy as jnp
import numpy as np
import scipy.linalg

from fuzzyflight.core.controller import Controller
from fuzzyflight.core.errors import ConfigError
from fuzzyflight.core.pytree import pytree_dataclass, static
from fuzzyflight.core.run_setup import Channels
from fuzzyflight.core.signals import names

FT = 0.3048  # m per ft
KNOT = 0.514444  # m/s per knot


def mil8785c_low_altitude(h: float, w20: float) -> dict[str, np.ndarray]:
    """MIL-F-8785C low-altitude Dryden parameters at altitude ``h`` [m] (10 ft ≤ h ≤ 1000 ft) for the
    wind speed at 20 ft ``w20`` [m/s] (light turbulence: 15 kt, moderate 30 kt, severe 45 kt).

    Returns ``sigma`` (3,) [m/s] and ``L`` (3,) [m] of the (u, v, w) components.
    """
    if not (10.0 * FT <= h <= 1000.0 * FT):
        raise ConfigError(f"the low-altitude Dryden model needs 3.05 m <= h <= 304.8 m, got h = {h:g} m")
    if not w20 >= 0.0:
        raise ConfigError(f"the wind speed at 20 ft must be >= 0, got {w20:g} m/s")
    hf = h / FT
    base = 0.177 + 0.000823 * hf
    L_uv = hf / base**1.2 * FT
    s_w = 0.1 * w20
    s_uv = s_w / base**0.4
    return {"sigma": np.array([s_uv, s_uv, s_w]), "L": np.array([L_uv, L_uv, h])}


def dryden_filter(sigma: float, L: float, V: float, order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """State-space ``(A, B, C)`` of the Dryden forming filter of one component for unit-intensity white
    noise (``order`` 1: longitudinal H_u; 2: lateral/vertical H_v, H_w; see the module docstring).

    Its output has the one-sided PSD ``Φ(ω) = |H(jω)|²/π`` of MIL-F-8785C (∫₀^∞ Φ dω = σ²).
    """
    if not (sigma >= 0 and L > 0 and V > 0):
        raise ConfigError(f"Dryden filter needs sigma >= 0, L > 0, V > 0 (got {sigma:g}, {L:g}, {V:g})")
    a = V / L
    if order == 1:  # σ √(2/a) · a/(s + a) as ẋ = −a x + b η
        return np.array([[-a]]), np.array([[sigma * math.sqrt(2.0 / a) * a]]), np.array([[1.0]])
    # σ √(1/a) (1 + √3 s/a)/(1 + s/a)² = k (a² + √3 a s)/(s + a)², controllable canonical form
    k = sigma / math.sqrt(a)
    A = np.array([[0.0, 1.0], [-a * a, -2.0 * a]])
    B = np.array([[0.0], [1.0]])
    C = k * np.array([[a * a, math.sqrt(3.0) * a]])
    return A, B, C


def discretise_noise(A: np.ndarray, B: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation of ``dx = A x dt + B dW`` over ``T`` (Van Loan 1978): ``(Φ, Q_d)``."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:], M[n:, n:] = -A, B @ B.T, A.T
    E = scipy.linalg.expm(M * T)
    Phi = E[n:, n:].T
    return Phi, Phi @ E[:n, n:]


def dryden_samples(sigma, L, V: float, T: float, n: int, rng: np.random.Generator, runs: int = 1) -> np.ndarray:
    """``runs`` independent realisations (runs, n, 3) of the (u, v, w) Dryden velocities [m/s] at
    period ``T`` [s], stationary from the first sample (each filter state starts from its stationary
    covariance ``P``, ``AP + PAᵀ + BBᵀ = 0``)."""
    out = np.empty((runs, n, 3))
    for j, order in enumerate((1, 2, 2)):
        A, B, C = dryden_filter(float(sigma[j]), float(L[j]), V, order)
        Phi, Qd = discretise_noise(A, B, T)
        P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
        x = rng.standard_normal((runs, len(A))) @ np.linalg.cholesky(P).T
        w = rng.standard_normal((n, runs, len(A))) @ np.linalg.cholesky(Qd).T
        c = C[0]
        for k in range(n):
            out[:, k, j] = x @ c
            x = x @ Phi.T + w[k]
    return out


@pytree_dataclass
class Wind:
    """Wind velocity and the force it puts on the airframe.

    Attributes: ``k_drag`` [N·s/m]; ``mean`` (3,) [m/s]; a 1-cosine gust of peak ``gust`` (3,) [m/s]
    starting at ``gust_t0`` [s] with half-length ``gust_d`` [s]; turbulence samples ``turb`` (n, 3)
    [m/s] at period ``turb_T`` [s] (static), linearly interpolated (held at the ends of the table).
    """

    k_drag: jnp.ndarray = None
    mean: jnp.ndarray = None
    gust: jnp.ndarray = None
    gust_t0: jnp.ndarray = None
    gust_d: jnp.ndarray = None
    turb: jnp.ndarray = None
    turb_T: float = static(0.01)

    def velocity(self, t):
        """Wind velocity (3,) [m/s] at time ``t`` [s]."""
        tau = (t - self.gust_t0) / self.gust_d
        g = jnp.where((tau >= 0.0) & (tau <= 2.0), 0.5 * (1.0 - jnp.cos(jnp.pi * tau)), 0.0)
        n = self.turb.shape[0]
        u = t / self.turb_T
        i = jnp.clip(jnp.floor(u), 0, n - 2).astype(jnp.int32)
        f = jnp.clip(u - i, 0.0, 1.0)
        turb = self.turb[i] * (1.0 - f) + self.turb[i + 1] * f
        return self.mean + g * self.gust + turb

    def force(self, t):
        """``F_w = k_D v_w(t)`` (3,) [N]."""
        return self.k_drag * self.velocity(t)


@pytree_dataclass
class WindForce:
    """The force of :class:`Wind` (3,) [N] as a function of time: the source of the run's dynamics
    disturbance on the plant's channels ``F_x``, ``F_y``, ``F_z`` (:func:`wind_channels`), as a
    ``[[disturbances]]`` waveform is on one channel. Continuous in ``t``, so the hold time
    ``t_hold`` is not used."""

    wind: Wind = None

    def __call__(self, t, t_hold=None):
        return self.wind.force(t)


def wind_channels(plant, wind: Wind) -> Channels:
    """The dynamics disturbance of ``plant`` (a :class:`~._model.Quadrotor6DOF`) that is the wind's
    force on its external-force channels ``F_x``, ``F_y``, ``F_z``. The plant stays the seed's
    quadrotor; the wind is part of the run's setup, like every other disturbance."""
    n = names(plant.disturbance_signals)
    return Channels(size=len(n), index=(tuple(n.index(a) for a in ("F_x", "F_y", "F_z")),), waves=(WindForce(wind),))


@pytree_dataclass
class DelayState:
    """The wrapped controller's state, the ring buffer of its commands (capacity, n_u) and the step."""

    inner: Any
    buf: jnp.ndarray
    k: jnp.ndarray


@pytree_dataclass
class Delayed(Controller):
    """A controller whose command reaches the plant ``delay_steps`` control periods late:
    ``u(t_k) = u_inner(t_{k−n})``, and ``u0`` before the first delayed command arrives.

    Build it with :meth:`around`; ``delay_steps`` is a leaf (a batch of runs may differ in it), the
    buffer capacity is static.
    """

    inner: Controller = None
    delay_steps: jnp.ndarray = None
    u0: jnp.ndarray = None
    capacity: int = static(64)

    @classmethod
    def create(cls, plant, control_period, **gains):
        raise ConfigError("Delayed wraps a built controller: use Delayed.around(controller, delay, ...)")

    @classmethod
    def around(cls, inner: Controller, delay: float, control_period: float, u0, *, capacity: int = 64) -> "Delayed":
        """Wrap ``inner`` with an input delay of ``delay`` [s], a whole number (below ``capacity``) of
        the control period [s]; ``u0`` (n_u,) is the input held until the first command arrives."""
        n = delay / control_period
        if not (delay >= 0 and abs(n - round(n)) < 1e-9 and round(n) < capacity):
            raise ConfigError(
                f"input delay {delay:g} s must be a whole number (< {capacity}) of control periods "
                f"of {control_period:g} s"
            )
        return cls(
            inner=inner, delay_steps=jnp.asarray(float(round(n))), u0=jnp.asarray(u0, dtype=float), capacity=capacity
        )

    @property
    def name(self) -> str:  # type: ignore[override]
        return self.inner.name

    @property
    def telemetry_signals(self):  # type: ignore[override]
        return self.inner.telemetry_signals

    @property
    def stochastic(self) -> bool:  # type: ignore[override]
        return self.inner.stochastic

    def init(self, y0, r0) -> DelayState:
        buf = jnp.broadcast_to(self.u0, (self.capacity,) + self.u0.shape) + 0.0 * y0[0]
        return DelayState(inner=self.inner.init(y0, r0), buf=buf, k=jnp.zeros((), jnp.int32))

    def step(self, state: DelayState, t, y, r, key):
        inner, u, tel = self.inner.step(state.inner, t, y, r, key)
        buf = state.buf.at[state.k % self.capacity].set(u)
        n = self.delay_steps.astype(jnp.int32)
        out = buf[(state.k - n) % self.capacity]  # before step n: the prefilled u0
        return DelayState(inner=inner, buf=buf, k=state.k + 1), out, tel


__all__ = [
    "Delayed",
    "DelayState",
    "Wind",
    "WindForce",
    "discretise_noise",
    "dryden_filter",
    "dryden_samples",
    "mil8785c_low_altitude",
    "wind_channels",
]

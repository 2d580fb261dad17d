"""T-S fuzzy model of the attitude dynamics (seed 001, Table 1: nine rules).

Premise variables φ and θ, operating points (φ_i, θ_j) ∈ {−π/4, 0, π/4}² (first axis
slowest). Local model i: the linearisation of the attitude model at (φ_i, θ_j, ω = 0, u = 0)::

    A_c,i = [[0, E(φ_i, θ_j)], [0, 0]],   B_c = [[0], [diag(1/Jxx, 1/Jyy, 1/Jzz)]]

A_c,i is nilpotent (A_c² = 0), so the zero-order-hold discretisation at t_s is exact in
closed form: ``A_i = I + t_s A_c,i``, ``B_i = t_s B_c + t_s²/2 A_c,i B_c``. The affine term is
``R_i = x_i⁺ − A_i x_i − B_i·0`` with x_i the operating point (the flow of an equilibrium is
the equilibrium itself), so R_i = (I − A_i) x_i = −t_s A_c,i x_i = 0 because ω_i = 0; it is
kept so that other linearisation points stay exact. Rule weights are normalised Gaussian
memberships (:func:`fuzzyflight.fuzzy.operating_point_grid`) and the model is
``x(k+1) = Σ h_i(φ, θ) (A_i x + B_i u + R_i)`` (Tanaka & Wang 2001, ch. 2).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ...core.pytree import pytree_dataclass
from ...fuzzy import OperatingPointGrid, blend, normalized_firing, operating_point_grid
from ._model import euler_rate_matrix

#: Table 1: roll and pitch operating values [rad].
OPERATING_VALUES = (-np.pi / 4, 0.0, np.pi / 4)
_GRID = operating_point_grid([OPERATING_VALUES, OPERATING_VALUES])


@pytree_dataclass
class TSModel:
    """Nine local discrete models and their Gaussian partition.

    Attributes
    ----------
    grid : OperatingPointGrid over (φ, θ)
    A : (9, 6, 6), B : (9, 6, 3), R : (9, 6)
    """

    grid: OperatingPointGrid
    A: jax.Array
    B: jax.Array
    R: jax.Array

    def weights(self, x) -> jax.Array:
        """Normalised rule weights h(φ, θ) (9,), Σ h = 1."""
        return normalized_firing(self.grid, x[:2])

    def blended(self, x):
        """(A(x), B(x), R(x)) = Σ h_i (A_i, B_i, R_i)."""
        return blend(self.weights(x), self.A, self.B, self.R)


def local_model(phi, theta, J, ts):
    """Exact ZOH discretisation (A, B, R) at (φ, θ, ω = 0) (module docstring)."""
    Ac = jnp.zeros((6, 6)).at[:3, 3:].set(euler_rate_matrix(phi, theta))
    Bc = jnp.zeros((6, 3)).at[3:, :].set(jnp.diag(1.0 / J))
    A = jnp.eye(6) + ts * Ac
    B = ts * Bc + 0.5 * ts**2 * Ac @ Bc
    x_op = jnp.zeros(6).at[0].set(phi).at[1].set(theta)
    R = x_op - A @ x_op
    return A, B, R


def ts_model(J, ts: float, sigma: float) -> TSModel:
    """The nine-rule model for inertias ``J`` (3,) [kg·m²], period ``ts`` [s] and membership
    width ``sigma`` [rad] on both premise variables (jittable in J and sigma)."""
    centers = _GRID.centers
    grid = OperatingPointGrid(centers=centers, sigmas=jnp.stack([sigma, sigma]) + 0.0 * centers[0])
    J = jnp.asarray(J, dtype=jnp.float64)
    A, B, R = jax.vmap(local_model, in_axes=(0, 0, None, None))(centers[:, 0], centers[:, 1], J, ts)
    return TSModel(grid=grid, A=A, B=B, R=R)

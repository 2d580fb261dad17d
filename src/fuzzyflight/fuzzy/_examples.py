"""Example systems shipped with the library (also under ``systems/``, loadable by name)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fuzzyflight.errors import ConfigError

from ._mamdani import MamdaniSystem, mamdani


def afflc_gamma(*, z_max: float = 1.0, gamma_min: float = 0.0, gamma_max: float = 1.0,
                centers: Sequence[float] = (-1.0, -0.5, 0.0, 0.5, 1.0), sigma: float = 0.2,
                small: Sequence[float] = (0.0, 0.0, 0.1, 0.35), medium: Sequence[float] = (0.2, 0.45, 0.75),
                big: Sequence[float] = (0.55, 0.85, 1.0, 1.0), n_points: int = 201,
                convention: str = "discrete") -> MamdaniSystem:
    """The AFFLC adaptive-gain map γ(Z) (seed 000; values from quadrotor.md §2.4, an interpretation).

    Input ``Z`` on [−z_max, z_max] with five Gaussian sets NB, NS, Z, PS, PB centred at
    ``centers``·z_max with width ``sigma``·z_max; output ``gamma`` on [γ_min, γ_max] with the
    asymmetric sets S (trapmf ``small``), M (trimf ``medium``), B (trapmf ``big``), given as fractions
    of the output range (γ = γ_min + f·(γ_max − γ_min)).  Rules NB→B, NS→M, Z→S, PS→M, PB→B; min AND,
    clipping implication, max aggregation, centroid on ``n_points`` (201) points.  Inputs outside the
    range are clipped (the §2.4 normalisation Z_n = clip(Z/Z_max, −1, 1)).

    Returns
    -------
    MamdaniSystem
        Evaluate as ``fis(z)`` (scalar or any array of Z values), jittable.
    """
    if not z_max > 0 or not gamma_max > gamma_min or not sigma > 0:
        raise ConfigError(f"need z_max > 0, sigma > 0 and gamma_max > gamma_min, got z_max={z_max}, "
                          f"sigma={sigma}, gamma=[{gamma_min}, {gamma_max}]", key="afflc_gamma")
    c = np.asarray(centers, dtype=float)
    if c.shape != (5,):
        raise ConfigError(f"centers must be 5 values (NB NS Z PS PB), got {list(c)}", key="afflc_gamma.centers")
    span = gamma_max - gamma_min
    g = lambda f: [gamma_min + span * float(v) for v in f]  # noqa: E731
    zin = ("Z", (-z_max, z_max), {n: ("gaussmf", [sigma * z_max, ci * z_max])
                                  for n, ci in zip(("NB", "NS", "Z", "PS", "PB"), c)})
    out = ("gamma", (gamma_min, gamma_max), {"S": ("trapmf", g(small)), "M": ("trimf", g(medium)),
                                             "B": ("trapmf", g(big))})
    rules = ["if Z is NB then gamma is B", "if Z is NS then gamma is M", "if Z is Z then gamma is S",
             "if Z is PS then gamma is M", "if Z is PB then gamma is B"]
    return mamdani([zin], [out], rules, name="afflc_gamma", n_points=n_points, convention=convention)

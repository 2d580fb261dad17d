"""The AFFLC adaptation-gain map γ(Z) of seed 000: a one-input Mamdani system (``docs/quadrotor.md``).

Input ``Z`` on [−z_max, z_max] with five Gaussian sets NB, NS, Z, PS, PB centred at
``centers``·z_max with width ``sigma``·z_max; output ``gamma`` on [γ_min, γ_max] with three sets
S, M, B given as fractions of the output range (γ = γ_min + f·(γ_max − γ_min)): by default
(``output_sets = "gaussian"``, as the paper's text says) three Gaussians ``gauss`` = rows
(σ, c) of S, M, B with unequal widths and spacing (the "non-symmetric output sets", which give the
map its asymmetric slopes: flat near Z = 0, steep at large |Z|); with ``output_sets =
"piecewise"`` the earlier asymmetric S (trapmf ``small``), M (trimf ``medium``), B (trapmf
``big``). Rule k: input set k → output set
``rule_table[k]`` (0 = S, 1 = M, 2 = B; default NB→B, NS→M, Z→S, PS→M, PB→B); min AND, clipping
implication, max aggregation, centroid on ``n_points`` points. Inputs outside the range are clipped
(the normalisation Z_n = clip(Z/Z_max, −1, 1)). The defaults are the normalised system the
controller uses (``systems/afflc_gamma.toml`` is the same system written to a file).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.fuzzy import MamdaniSystem, mamdani

INPUT_SETS = ("NB", "NS", "Z", "PS", "PB")
OUTPUT_SETS = ("S", "M", "B")


def afflc_gamma(
    *,
    z_max: float = 1.0,
    gamma_min: float = 0.0,
    gamma_max: float = 1.0,
    centers: Sequence[float] = (-1.0, -0.5, 0.0, 0.5, 1.0),
    sigma: float = 0.2,
    small: Sequence[float] = (0.0, 0.0, 0.1, 0.35),
    medium: Sequence[float] = (0.2, 0.45, 0.75),
    big: Sequence[float] = (0.55, 0.85, 1.0, 1.0),
    rule_table: Sequence[int] = (2, 1, 0, 1, 2),
    gauss: Sequence[Sequence[float]] = ((0.12, 0.0), (0.15, 0.4), (0.25, 1.0)),
    output_sets: str = "gaussian",
    n_points: int = 201,
    convention: str = "discrete",
) -> MamdaniSystem:
    """The γ(Z) Mamdani system (see the module docstring); evaluate as ``fis(z)``, jittable.

    Raises
    ------
    ConfigError
        For ``z_max ≤ 0``, ``sigma ≤ 0``, ``gamma_max ≤ gamma_min``, centres that are not 5 values,
        a rule table that is not 5 entries in {0, 1, 2}, an unknown ``output_sets`` or Gaussian
        output sets that are not 3 rows (σ > 0, c).
    """
    sigma = float(np.asarray(sigma))
    if not z_max > 0 or not gamma_max > gamma_min or not sigma > 0:
        raise ConfigError(
            f"need z_max > 0, sigma > 0 and gamma_max > gamma_min, got z_max={z_max}, "
            f"sigma={sigma}, gamma=[{gamma_min}, {gamma_max}]",
            key="afflc_gamma",
        )
    c = np.asarray(centers, dtype=float).reshape(-1)
    if c.shape != (5,):
        raise ConfigError(f"mf_centers needs 5 values (NB NS Z PS PB), got {c.tolist()}", key="mf_centers")
    table = np.asarray(rule_table, dtype=float).reshape(-1)
    if table.shape != (5,) or not np.all(np.isin(table, (0, 1, 2))):
        raise ConfigError(
            f"rule_table needs 5 entries in {{0, 1, 2}} (S, M, B), got {table.tolist()}", key="rule_table"
        )
    span = gamma_max - gamma_min
    g = lambda f: [gamma_min + span * float(v) for v in np.asarray(f, dtype=float)]  # noqa: E731
    zin = ("Z", (-z_max, z_max), {n: ("gaussmf", [sigma * z_max, float(ci) * z_max]) for n, ci in zip(INPUT_SETS, c)})
    if output_sets == "gaussian":
        gs = np.asarray(gauss, dtype=float)
        if gs.shape != (3, 2) or not np.all(gs[:, 0] > 0):
            raise ConfigError(
                f"out_gauss needs 3 rows (sigma > 0, centre) for S, M, B, got {gs.tolist()}", key="out_gauss"
            )
        sets = {
            n: ("gaussmf", [span * float(sg), gamma_min + span * float(cg)]) for n, (sg, cg) in zip(OUTPUT_SETS, gs)
        }
    elif output_sets == "piecewise":
        sets = {"S": ("trapmf", g(small)), "M": ("trimf", g(medium)), "B": ("trapmf", g(big))}
    else:
        raise ConfigError(f"output_sets must be 'gaussian' or 'piecewise', got {output_sets!r}", key="output_sets")
    out = ("gamma", (gamma_min, gamma_max), sets)
    rules = [f"if Z is {s} then gamma is {OUTPUT_SETS[int(k)]}" for s, k in zip(INPUT_SETS, table)]
    return mamdani([zin], [out], rules, name="afflc_gamma", n_points=n_points, convention=convention)

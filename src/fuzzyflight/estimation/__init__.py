"""Generic estimation blocks: unscented Kalman filter (+ adaptive noise),
disturbance observers, high-order differentiators. Vehicle-free, pure JAX
functions of explicit state (jittable, vmappable). See ``docs/estimation.md``."""

from fuzzyflight.estimation._ukf import (
    FLAG_INNOVATION_FACTOR,
    FLAG_NONFINITE,
    FLAG_POSTERIOR_FACTOR,
    FLAG_PRIOR_FACTOR,
    SigmaPoints,
    UKFState,
    julier_sigma_points,
    merwe_scaled_sigma_points,
    sigma_points,
    ukf_init,
    ukf_predict,
    ukf_update,
    unscented_transform,
)

__all__ = [
    "FLAG_INNOVATION_FACTOR",
    "FLAG_NONFINITE",
    "FLAG_POSTERIOR_FACTOR",
    "FLAG_PRIOR_FACTOR",
    "SigmaPoints",
    "UKFState",
    "julier_sigma_points",
    "merwe_scaled_sigma_points",
    "sigma_points",
    "ukf_init",
    "ukf_predict",
    "ukf_update",
    "unscented_transform",
]

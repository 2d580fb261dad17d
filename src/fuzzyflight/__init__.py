"""fuzzyflight: adaptive fuzzy flight control on a JAX float64 core."""

from __future__ import annotations

import os as _os

# Batched simulations are sharded over one XLA host device per core (a vmapped scan runs on one
# thread otherwise). Only effective if the JAX backend has not been initialised yet; set
# FUZZYFLIGHT_HOST_DEVICES=1 to keep a single device.
if "xla_force_host_platform_device_count" not in _os.environ.get("XLA_FLAGS", ""):
    _n = _os.environ.get("FUZZYFLIGHT_HOST_DEVICES") or str(_os.cpu_count() or 1)
    _os.environ["XLA_FLAGS"] = (_os.environ.get("XLA_FLAGS", "") + f" --xla_force_host_platform_device_count={_n}").strip()

import jax as _jax  # noqa: E402

_jax.config.update("jax_enable_x64", True)

__version__ = "0.1.0"

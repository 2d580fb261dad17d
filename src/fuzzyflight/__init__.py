"""fuzzyflight: adaptive fuzzy flight control on a JAX float64 core."""

from __future__ import annotations

import jax as _jax

_jax.config.update("jax_enable_x64", True)

__version__ = "0.1.0"

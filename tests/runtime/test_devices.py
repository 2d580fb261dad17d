"""Device helpers of the runtime: ``computed_once`` keeps values and makes a kernel boundary."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.runtime.devices import computed_once


def test_computed_once_is_a_kernel_boundary_that_keeps_the_values():
    """The values come back unchanged (jit and vmap, any non-NaN token), and the compiled
    program keeps them in a kernel of their own (a conditional: XLA drops optimization
    barriers)."""

    def f(t, x):
        s, c = computed_once((jnp.sin(x), jnp.cos(x)), t)
        return jnp.concatenate([s * c, s + c, s - c])

    def ref(t, x):
        return jnp.concatenate([jnp.sin(x) * jnp.cos(x), jnp.sin(x) + jnp.cos(x), jnp.sin(x) - jnp.cos(x)])

    x = jnp.linspace(-3.0, 3.0, 7)
    for t in (0.0, -2.5, 1e300):
        np.testing.assert_allclose(jax.jit(f)(t, x), ref(t, x), rtol=1e-15, atol=1e-15)
    xs = jnp.stack([x, 2 * x])
    np.testing.assert_allclose(
        jax.vmap(f, in_axes=(None, 0))(0.3, xs), jax.vmap(ref, in_axes=(None, 0))(0.3, xs), rtol=1e-15, atol=1e-15
    )
    assert " conditional(" in jax.jit(f).lower(0.0, x).compile().as_text()

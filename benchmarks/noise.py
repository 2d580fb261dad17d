"""Measurement noise: the simulator's counter-based stream against ``jax.random``'s Threefry normals.

Prints, in this process, for 12 noise channels per control step (the quadrotor's):

1. bulk cost per standard normal (6 M numbers, one call): the stream's float32 inverse normal
   CDF, the float64 one it used before (same bits, 53 of them), and Threefry;
2. cost per vehicle-step inside a ``scan`` over 60 000 steps for a batch of 100 runs, drawn as
   the simulator does it now (the step's 12 numbers in a kernel of their own,
   ``fuzzyflight.core.plant.computed_once``), as it did before (the numbers of a chunk of 1000 steps
   in one call), and with Threefry (one ``normal(fold_in(key, chunk), (100, 10, 12))`` per chunk
   of 100 log blocks);
3. XLA compile time of each of those programs (with the simulator's XLA options).

Run:  python benchmarks/noise.py
"""

from __future__ import annotations

import os
import time

import jax
import jax.numpy as jnp

import fuzzyflight  # noqa: F401  (float64)
from fuzzyflight.runtime import noise as _noise
from fuzzyflight.runtime.devices import computed_once, jit

B, STEPS, NY = 100, 60_000, 12


def cpu_time(fn, *args) -> float:
    jax.block_until_ready(fn(*args))
    t0 = time.process_time()
    jax.block_until_ready(fn(*args))
    return time.process_time() - t0


def float64_normal(seed, index):
    """The stream's numbers before 2026-12-16: 53 bits, ``√2·erf⁻¹(2u − 1)`` in float64."""
    u = ((_noise.splitmix64(seed, index) >> jnp.uint64(11)).astype(jnp.float64) + 0.5) * 2.0**-53
    return jnp.sqrt(2.0) * jax.lax.erf_inv(2.0 * u - 1.0)


def inline_program():
    def one(seed):
        ch = jnp.arange(NY, dtype=jnp.uint64)

        def step(c, k):
            return c + computed_once(_noise.standard_normal(seed, k * NY + ch), c).sum(), None

        return jax.lax.scan(step, 0.0, jnp.arange(STEPS, dtype=jnp.uint64))[0]

    return jit(jax.vmap(one))


def chunked_program():
    def one(seed):
        ch = jnp.arange(NY, dtype=jnp.uint64)

        def chunk(c, i):
            k = i * 1000 + jnp.arange(1000, dtype=jnp.uint64)
            n = _noise.standard_normal(seed, k[:, None] * NY + ch)
            return jax.lax.scan(lambda c2, nb: (c2 + nb.sum(), None), c, n)[0], None

        return jax.lax.scan(chunk, 0.0, jnp.arange(STEPS // 1000, dtype=jnp.uint64))[0]

    return jit(jax.vmap(one))


def threefry_program():
    def one(key):
        def chunk(c, i):
            n = jax.random.normal(jax.random.fold_in(key, i), (100, 10, NY))
            return jax.lax.scan(lambda c2, nb: (c2 + nb.sum(), None), c, n)[0], None

        return jax.lax.scan(chunk, 0.0, jnp.arange(STEPS // 1000))[0]

    return jit(jax.vmap(one))


def main() -> None:
    load = os.getloadavg()
    print(f"machine: {os.cpu_count()} CPUs, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    n = 6_000_000
    idx = jnp.arange(n, dtype=jnp.uint64)
    t_sm = cpu_time(jax.jit(lambda s: _noise.standard_normal(s, idx)), jnp.uint64(1))
    t_64 = cpu_time(jax.jit(lambda s: float64_normal(s, idx)), jnp.uint64(1))
    t_tf = cpu_time(jax.jit(lambda s: jax.random.normal(jax.random.key(s), (n,))), 1)
    print(
        f"bulk, ns per normal: SplitMix64 + float32 erf^-1 (the stream) {t_sm / n * 1e9:5.1f}, "
        f"+ float64 erf^-1 (before) {t_64 / n * 1e9:5.1f} ({t_64 / t_sm:.1f}x), "
        f"Threefry {t_tf / n * 1e9:5.1f} ({t_tf / t_sm:.1f}x)"
    )
    seeds = jnp.arange(B, dtype=jnp.uint64) * 7919
    keys = jax.vmap(jax.random.key)(jnp.arange(B))
    rows = []
    for label, prog, arg in (
        ("per step, own kernel", inline_program(), seeds),
        ("chunks of 1000 steps", chunked_program(), seeds),
        ("chunked Threefry", threefry_program(), keys),
    ):
        lowered = prog.lower(arg)
        t0 = time.perf_counter()
        compiled = lowered.compile()
        t_compile = time.perf_counter() - t0
        t_run = cpu_time(compiled, arg)
        rows.append((label, t_compile, t_run / (B * STEPS) * 1e6))
    for label, tc, us in rows:
        print(f"in a scan, {label:20s}: {us:.3f} us CPU per vehicle-step ({NY} normals), compile {tc:.2f} s")
    for label, tc, us in rows[1:]:
        print(f"ratio {label} / {rows[0][0]}: run {us / rows[0][2]:.1f}x, compile {tc / rows[0][1]:.1f}x")


if __name__ == "__main__":
    main()

"""Device placement: how many XLA host (CPU) devices batched simulations are sharded over.

Importing fuzzyflight changes nothing here; a program (or the CLI, at start-up) calls
:func:`configure` once, *before* JAX first computes anything: XLA fixes its host device count
when its backend starts, so a later call that asks for a different count is an error.

Also how the simulator's programs are compiled: :func:`jit` (XLA options),
:func:`gc_paused` (no garbage-collector passes while tracing) and :func:`computed_once` (a
kernel boundary XLA:CPU keeps).
"""

from __future__ import annotations

import contextlib
import gc
import os
import re
import sys
import threading

from ..core.errors import ConfigError

__all__ = ["configure", "backend_started", "DEVICES_ENV"]

#: Environment variable the CLI reads for :func:`configure` (an integer or ``cores``).
DEVICES_ENV = "FUZZYFLIGHT_HOST_DEVICES"
_FLAG = "--xla_force_host_platform_device_count"


def _count(devices: int | str) -> int:
    if isinstance(devices, str) and devices.strip().lower() == "cores":
        return os.cpu_count() or 1
    try:
        n = int(devices)
    except (TypeError, ValueError):
        n = 0
    if isinstance(devices, bool) or n < 1 or str(n) != str(devices).strip():
        raise ConfigError(f"devices must be an integer >= 1 or 'cores', got {devices!r}", key="devices")
    return n


def backend_started() -> bool:
    """Whether JAX has started its backends in this process (after which the devices are fixed)."""
    if "jax" not in sys.modules:
        return False
    from jax._src import xla_bridge

    return bool(xla_bridge.backends_are_initialized())


def configure(devices: int | str = "cores", *, strict: bool = True) -> int:
    """Shard batched simulations over ``devices`` XLA host devices (``"cores"``: one per CPU core).

    ``vmap`` over a batch runs on one thread per device, so on a multi-core CPU a batch is
    split over several host devices (:func:`fuzzyflight.simulate_batch` does that for every
    device it finds). Call this before the first JAX computation of the process (the CLI calls
    it at start-up with ``$FUZZYFLIGHT_HOST_DEVICES``, default ``cores``). Without a call, JAX
    keeps its default (one CPU device), which is the right choice inside a Dask worker or any
    program that places its own work.

    Parameters
    ----------
    devices
        Device count, or ``"cores"``.
    strict
        If JAX has already started with another device count: raise (``True``) or keep the
        current count (``False``).

    Returns
    -------
    int
        The device count batched simulations will use.

    Raises
    ------
    ConfigError
        A bad count, or (``strict``) a call after JAX started with a different count.
    """
    n = _count(devices)
    if backend_started():
        import jax

        have = len(jax.local_devices())
        if have != n and strict:
            raise ConfigError(
                f"fuzzyflight.configure(devices={devices!r}) came too late: JAX has already started "
                f"with {have} device(s), and XLA fixes the host device count when it starts. Call "
                "configure() first thing, before any simulation or other JAX computation."
            )
        return have
    if "jax" in sys.modules:
        sys.modules["jax"].config.update("jax_num_cpu_devices", n)
    else:  # read by XLA when its backend starts
        flags = re.sub(rf"{_FLAG}=\S+", "", os.environ.get("XLA_FLAGS", "")).strip()
        os.environ["XLA_FLAGS"] = f"{flags} {_FLAG}={n}".strip()
    return n


#: XLA options of every simulation ``jit`` (read only by the CPU compiler; measured in
#: docs/performance.md). ``xla_cpu_use_fusion_emitters=False`` keeps XLA:CPU's loop emitters for
#: elementwise fusions: the closed loops compile faster and run as fast.
#: ``xla_cpu_copy_insertion_use_region_analysis`` lets the loops update their carries in place
#: instead of copying them. LLVM's optimisation level 2 instead of 3
#: (``xla_backend_optimization_level``) compiles the MPC loops faster with unchanged run times.
COMPILER_OPTIONS = {
    "xla_cpu_use_fusion_emitters": False,
    "xla_cpu_copy_insertion_use_region_analysis": True,
    "xla_backend_optimization_level": 2,
}


def jit(fn, **kwargs):
    """``jax.jit`` with :data:`COMPILER_OPTIONS`."""
    import jax

    return jax.jit(fn, compiler_options=COMPILER_OPTIONS, **kwargs)


def computed_once(values, token):
    """``values`` (a pytree of arrays) unchanged, but computed by an XLA kernel of their own.

    XLA:CPU emits a fusion whose root concatenates scalar expressions (a plant's
    ``ẋ = concatenate([...])``) one output element at a time, and recomputes every shared
    subexpression once per component that uses it (the quadrotor's ẋ would evaluate its
    sine–cosine pairs and its thrust several times per Runge–Kutta stage); the values are the
    same. ``lax.optimization_barrier`` would say this, but XLA:CPU drops it; a ``lax.cond`` is a
    boundary it keeps. Its predicate ``token == token`` is true for any ``token`` that is not NaN
    (pass the time); it is opaque to XLA, which would otherwise fold the branch away."""
    import jax
    import jax.numpy as jnp

    return jax.lax.cond(token == token, lambda: values, lambda: jax.tree.map(jnp.zeros_like, values))


def to_device(value):
    """A float64 device array of a Python or numpy value, without an XLA compile
    (``jnp.asarray`` compiles a small program for each new shape)."""
    import jax
    import numpy as np

    return jax.device_put(np.asarray(value, dtype=np.float64))


_gc_lock = threading.Lock()
_gc_depth = 0
_gc_was_enabled = False


@contextlib.contextmanager
def gc_paused():
    """Python's cyclic garbage collector off while JAX traces and compiles a closed loop.

    Tracing allocates millions of short-lived objects, and the collector's full passes over the
    whole heap (JAX, pandas, matplotlib loaded) are a large part of the tracing time, for no
    saving in peak memory. Reference counting still frees what it can; nested and concurrent uses
    (threads) share one pause."""
    global _gc_depth, _gc_was_enabled
    with _gc_lock:
        if _gc_depth == 0:
            _gc_was_enabled = gc.isenabled()
            gc.disable()
        _gc_depth += 1
    try:
        yield
    finally:
        with _gc_lock:
            _gc_depth -= 1
            if _gc_depth == 0 and _gc_was_enabled:
                gc.enable()

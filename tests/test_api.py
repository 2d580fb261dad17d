"""The top-level API: lazy imports, explicit device placement (sharded batches equal unsharded runs)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

import fuzzyflight
from fuzzyflight.core.errors import ConfigError


def _python(code: str) -> str:
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_import_is_lazy_and_every_public_name_resolves():
    out = _python("""
        import os, sys
        flags = os.environ.get("XLA_FLAGS")
        import fuzzyflight as ff
        print(sorted(m for m in ("jax", "matplotlib", "pandas", "fuzzyflight.quadrotor", "fuzzyflight.core.sim")
                     if m in sys.modules))
        print(os.environ.get("XLA_FLAGS") != flags)  # no device setting changed by the import
        for n in ff.__all__:
            getattr(ff, n)
        print("matplotlib" in sys.modules, ff.simulate is __import__("fuzzyflight.core.sim").core.sim.simulate)
        import jax.numpy as jnp
        print(jnp.asarray(1.0).dtype)
    """).split("\n")
    assert out[:4] == ["[]", "False", "False True", "float64"]


@pytest.mark.slow
def test_configured_devices_shard_batches_with_the_same_results():
    """Three runs over two host devices (one padded): metrics-only, full logs and single runs agree."""
    out = _python("""
        import numpy as np
        import fuzzyflight as ff
        assert ff.configure(devices=2) == 2
        import jax
        sc = ff.load_scenario("oscillator-regulation")
        plant, ctrl = sc.true_plant(), sc.controller("state-feedback")
        bm = ff.batch_metrics(plant, ctrl, sc, ff.Batch(seeds=[5, 6, 7]), sc.spec.metrics)
        full = ff.simulate_batch(plant, ctrl, sc, [5, 6, 7])
        single = [ff.simulate(plant, ctrl, sc, s) for s in (5, 6, 7)]
        for i, tr in enumerate(single):
            assert np.allclose(full.signals["state.q"][i], tr["state.q"], rtol=0, atol=1e-12)
            for row in tr.metrics(sc.spec.metrics):
                assert np.isclose(bm.values[row.metric][i], row.value, rtol=1e-12, atol=1e-15), row
        print(len(jax.local_devices()))
        try:
            ff.configure(devices=1)
        except ff.ConfigError as e:
            print("late:", "came too late" in str(e))
    """).split("\n")
    assert out[:2] == ["2", "late: True"]


@pytest.mark.parametrize("bad", [0, -2, "many", 1.5, True])
def test_bad_device_counts_are_config_errors(bad):
    with pytest.raises(ConfigError, match="devices must be an integer"):
        fuzzyflight.configure(devices=bad)


def test_gc_pause_nests_across_threads_and_restores_the_collector():
    """The collector is off while any user (nested, or in another thread) is inside
    gc_paused, back on when the last leaves, even after an exception, and left off when the
    program had turned it off itself."""
    import gc
    import threading

    from fuzzyflight.runtime.devices import gc_paused

    assert gc.isenabled()
    inside, leave = threading.Event(), threading.Event()

    def other():
        with gc_paused():
            inside.set()
            leave.wait(5)

    t = threading.Thread(target=other)
    with gc_paused():
        assert not gc.isenabled()
        t.start()
        inside.wait(5)
        with pytest.raises(RuntimeError):
            with gc_paused():
                raise RuntimeError("boom")
        assert not gc.isenabled()
    assert not gc.isenabled()  # the thread is still inside
    leave.set()
    t.join(5)
    assert gc.isenabled()
    gc.disable()
    try:
        with gc_paused():
            pass
        assert not gc.isenabled()
    finally:
        gc.enable()

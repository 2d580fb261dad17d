"""The executable store: programs keyed without tracing, results bit-equal to a fresh compile,
and every way an entry can be wrong ends in a recompile, never in a wrong result."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import jax
import numpy as np
import pytest

from fuzzyflight.core.pytree import pytree_dataclass, static
from fuzzyflight.experiments import _run, run_scenario
from fuzzyflight.runtime import executables as X
from fuzzyflight.runtime.devices import jit
from fuzzyflight.scenarios import from_dict

OSC = {
    "name": "store-osc",
    "controllers": ["state-feedback", "pd"],
    "time": {"duration": 1.0, "dt": 0.001, "control_period": 0.01},
    "plant": {"name": "damped-oscillator", "params": {"m": 1.0, "c": 0.4, "k": 4.0, "u_max": 20.0}},
    "controller": {"state-feedback": {"K": [[20.0, 6.0]]}, "pd": {"kp": 20.0, "kd": 6.0}},
    "reference": {"kind": "setpoint", "values": {"q": 0.5}, "units": {"q": "m"}},
    "initial_state": {"q": 1.0},
    "noise": {"q": 0.002},
    "metrics": [{"kind": "rmse", "signals": ["state.q"], "references": ["ref.q"]}],
}


@pytest.fixture
def store(tmp_path, monkeypatch):
    where = tmp_path / "store"
    monkeypatch.setattr(X, "directory", lambda: where)
    monkeypatch.setattr(X, "_IN_MEMORY", {})  # what earlier tests ran is not this store's
    return where


@pytest.fixture
def programs(monkeypatch):
    """Every :class:`Program` made, in order."""
    made = []
    real = X.Program.__post_init__

    def post_init(self):
        real(self)
        made.append(self)

    monkeypatch.setattr(X.Program, "__post_init__", post_init)
    return made


def _same(a, b):
    la, lb = jax.tree.leaves(a), jax.tree.leaves(b)
    return len(la) == len(lb) and all(np.array_equal(x, y, equal_nan=True) for x, y in zip(la, lb))


def test_a_stored_run_is_not_traced_and_gives_the_same_bits(store, programs, monkeypatch):
    sc = from_dict(OSC, source="store.toml")
    first = run_scenario(sc, noise_seeds=2)
    # the closed loops (one program per group of controllers, a group per device), then the
    # metrics of each controller: one program, read once
    loops = len(_run._groups(OSC["controllers"], len(jax.local_devices())))
    assert [p.source for p in programs] == ["compiled"] * (loops + 1) + ["memory"]
    assert len(list(store.glob("*.bin"))) == loops + 1
    programs.clear()
    again = run_scenario(from_dict(OSC, source="store.toml"), noise_seeds=2)  # built afresh: equal keys
    assert [(p.traced, p.source) for p in programs] == [(None, "memory")] * (loops + 2)
    X._IN_MEMORY.clear()  # as in a new process
    programs.clear()
    again = run_scenario(from_dict(OSC, source="store.toml"), noise_seeds=2)
    assert [(p.traced, p.source) for p in programs] == [(None, "store")] * (loops + 1) + [(None, "memory")]
    monkeypatch.setattr(X, "directory", lambda: None)  # no store: JAX compiles as usual
    plain = run_scenario(sc, noise_seeds=2)
    assert programs[-1].source == "jax" and programs[-1].key is None
    for other in (again, plain):
        assert other.metrics.equals(first.metrics)
        for n, tr in first.trajectories.items():
            assert _same(tr.signals, other.trajectories[n].signals)


@pytest.mark.parametrize(
    "change",
    [
        {"time": {"duration": 1.0, "dt": 0.0005, "control_period": 0.01}},  # static: the sub-step count
        {"time": {"duration": 1.5, "dt": 0.001, "control_period": 0.01}},  # static: the number of samples
    ],
)
def test_the_key_changes_with_the_static_configuration_but_not_with_values(change, store, programs):
    base = from_dict(OSC, source="a.toml")
    before = run_scenario(base, ["pd"], noise_seeds=1)
    gains = run_scenario(base, ["pd"], noise_seeds=1, gains={"pd": {"kp": 33.0}})  # a gain is a value
    assert programs[2].key == programs[0].key and programs[2].source == "memory"
    assert abs(gains.value("pd", "rmse_q") / before.value("pd", "rmse_q") - 1) > 1e-3  # and it is used
    run_scenario(base, ["pd"], noise_seeds=2)  # the batch's shape
    assert programs[4].key != programs[0].key and programs[4].source == "compiled"
    run_scenario(from_dict({**OSC, **change}, source="b.toml"), ["pd"], noise_seeds=1)
    assert programs[6].key not in (programs[0].key, programs[4].key) and programs[6].source == "compiled"


@pytree_dataclass
class _Args:
    x: jax.Array
    n: int = static(2)
    how: object = static(None)


def _f(a: _Args):
    return a.x * a.n


def test_key_describes_static_fields_leaf_types_and_refuses_what_it_cannot_name():
    put = jax.device_put
    k = X.key("f", (_Args(put(np.ones(3))),))
    assert k == X.key("f", (_Args(put(np.full(3, 7.0))),))  # values do not enter
    assert k != X.key("g", (_Args(put(np.ones(3))),))
    assert k != X.key("f", (_Args(put(np.ones(3)), n=3),))
    assert k != X.key("f", (_Args(put(np.ones(4))),))
    assert k != X.key("f", (_Args(put(np.ones(3, np.float32))),))
    assert k != X.key("f", (_Args(put(np.ones(3)), how=np.arange(3)),))
    assert X.key("f", (_Args(put(np.ones(3)), how=np.arange(3)),)) != X.key(
        "f", (_Args(put(np.ones(3)), how=np.arange(1, 4)),)
    )
    assert X.key("f", (_Args(put(np.ones(3)), how=_f),)) is not None  # a module-level function has a name
    assert X.key("f", (_Args(put(np.ones(3)), how=lambda a: a),)) is None  # a lambda does not
    assert X.key("f", (_Args(put(np.ones(3)), how=object()),)) is None


def test_an_unreadable_entry_is_compiled_again(store):
    fn = jit(_f)
    dev = jax.local_devices()[0]
    args = (jax.device_put(_Args(np.arange(4.0)), dev),)

    def program():
        return X.Program("f", fn, args, dev, lambda: fn.trace(*args))

    first = program()
    np.testing.assert_array_equal(first.run(), 2 * np.arange(4.0))
    path = X._path(first.key)
    path.write_bytes(b"not an executable")
    X._IN_MEMORY.clear()  # as in a new process
    broken = program()
    assert broken.traced is None  # the file exists: not traced until it fails to load
    np.testing.assert_array_equal(broken.run(), 2 * np.arange(4.0))
    assert broken.source == "compiled" and program().source == "" and program().traced is None
    X._IN_MEMORY.clear()
    fresh = program()
    fresh.run()
    assert fresh.source == "store"


def _in_a_new_process(body: str, cache) -> subprocess.CompletedProcess:
    """``body`` run by a fresh interpreter (no ``XLA_``/``JAX_`` variables) after the common
    imports, with JAX's cache (and so the store) in ``cache`` and ``dev`` the first device."""
    script = textwrap.dedent(f"""
        import pickle
        import jax, jax.numpy as jnp, numpy as np
        import fuzzyflight
        from fuzzyflight.runtime import executables as X
        from fuzzyflight.runtime.devices import jit

        jax.config.update("jax_compilation_cache_dir", {str(cache)!r})
        dev = jax.local_devices()[0]
    """) + textwrap.dedent(body)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("XLA_", "JAX_"))}
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=900)


def test_an_entry_serialised_without_its_kernels_is_compiled_again(tmp_path):
    """An executable JAX loaded from its own cache serialises without its kernels, and fails
    only when called. Planted in the store, it is detected, deleted and replaced."""
    p = _in_a_new_process(
        f"""
        from jax.experimental import serialize_executable as se

        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        def f(x):
            return jnp.sin(x) * 2.0 + jnp.cumsum(x)
        fn = jit(f)
        args = (jax.device_put(np.arange(100.0), dev),)
        fn.trace(*args).lower().compile()  # compiled: JAX writes it to its cache
        jax.clear_caches()
        cached = fn.trace(*args).lower().compile()  # read back from JAX's cache
        exe, _, out_tree = se.serialize(cached)
        k = X.key("poisoned", args)
        X._write(X._path(k), pickle.dumps((exe, out_tree, False)))
        for entry in __import__("pathlib").Path({str(tmp_path)!r}).glob("jit_f-*"):
            entry.unlink()  # JAX's copy: without it, the program compiles afresh and can be stored
        jax.clear_caches()  # and the one in memory
        p = X.Program("poisoned", fn, args, dev, lambda: fn.trace(*args))
        assert p.traced is None
        out = p.run()
        expected = np.sin(np.arange(100.0)) * 2.0 + np.cumsum(np.arange(100.0))
        X._IN_MEMORY.clear()  # as in a new process
        again = X.Program("poisoned", fn, args, dev, lambda: fn.trace(*args))
        loaded = again.traced is None
        print(p.source, np.allclose(out, expected), loaded, np.allclose(again.run(), expected), again.source)
    """,
        tmp_path,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.split() == ["compiled", "True", "True", "True", "store"]


def test_an_executable_from_jax_cache_is_run_but_never_stored_without_its_kernels(tmp_path):
    """A store compile that JAX's own cache answers (a copy written outside the store) is seen
    through JAX's monitoring events: its bytes are tried before they are written, and it runs."""
    p = _in_a_new_process(
        """
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        def f(x):
            return jnp.cos(x) * 3.0 + jnp.cumsum(x)
        fn = jit(f)
        args = (jax.device_put(np.arange(100.0), dev),)
        fn.trace(*args).lower().compile()  # compiled outside the store: JAX writes it to its cache
        jax.clear_caches()
        p = X.Program("from-jax", fn, args, dev, lambda: fn.trace(*args))
        out = p.run()
        expected = np.cos(np.arange(100.0)) * 3.0 + np.cumsum(np.arange(100.0))
        X._IN_MEMORY.clear()
        jax.clear_caches()
        again = X.Program("from-jax", fn, args, dev, lambda: fn.trace(*args))
        print(p.source, np.allclose(out, expected), X._path(p.key).exists(), again.traced is not None,
              np.allclose(again.run(), expected))
    """,
        tmp_path,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.split() == ["jax", "True", "False", "True", "True"]


def test_a_stored_program_that_calls_lapack_runs_in_a_process_that_lowered_nothing(tmp_path):
    """jaxlib binds its LAPACK kernels when it lowers the first linear-algebra operation; a
    process that only loads a stored executable lowers none (running one crashed: the attitude
    controllers' QP solves on a warm `fuzzyflight run attitude-disturbance`)."""
    body = """
        def f(a, b):
            return jnp.linalg.solve(a @ a.T + 4.0 * jnp.eye(4), b)
        fn = jit(f)
        a = np.arange(16.0).reshape(4, 4) / 10.0
        args = jax.device_put((a, np.ones(4)), dev)
        p = X.Program("lapack", fn, args, dev, lambda: fn.trace(*args))
        out = np.asarray(p.run())
        print(p.source, np.allclose(out, np.linalg.solve(a @ a.T + 4.0 * np.eye(4), np.ones(4))))
    """
    runs = [_in_a_new_process(body, tmp_path) for _ in range(2)]
    assert [r.returncode for r in runs] == [0, 0], runs[-1].stderr[-2000:]
    assert [r.stdout.split() for r in runs] == [["compiled", "True"], ["store", "True"]]


@pytest.mark.slow
def test_the_main_jobs_controllers_give_the_same_bits_from_a_fresh_compile_the_store_and_jax_cache(tmp_path):
    # seed-000 controllers (sliding mode, fuzzy, adaptive fuzzy: one of each family of the main job's
    # six) on a shortened payload scenario, each a fresh `fuzzyflight run`:
    # no cache at all; an empty cache (compiled, then stored); that cache again (every loop and
    # metric program read back from the store, the small eager programs from JAX's cache)
    import tomli_w

    from fuzzyflight.quadrotor.position.short import onpath_dict

    d = onpath_dict()
    d.update(
        name="store-payload",
        controllers=["smc", "flc", "afflc"],
        events=[dict(t=1.0, param="m", add=2.0), dict(t=2.0, param="m", add=-2.0)],
    )
    d["time"]["duration"] = 3.0
    d["metrics"] = [m for m in d["metrics"] if m.get("t_end", 0.0) <= 3.0 and m.get("t_start", 0.0) < 3.0]
    (tmp_path / "s.toml").write_text(tomli_w.dumps(d))
    cache = tmp_path / "cache"
    outs = {}
    for name, where in (("fresh", "0"), ("cold", str(cache)), ("warm", str(cache))):
        env = {
            **{k: v for k, v in os.environ.items() if not k.startswith(("XLA_", "JAX_"))},
            "FUZZYFLIGHT_JAX_CACHE": where,
        }
        p = subprocess.run(
            [
                sys.executable,
                "-m",
                "fuzzyflight.cli",
                "run",
                str(tmp_path / "s.toml"),
                "--out",
                str(tmp_path / name),
                "--no-figures",
                "--noise-seeds",
                "1",
            ],
            capture_output=True,
            text=True,
            env=env,
            timeout=600,
        )
        assert p.returncode == 0, p.stderr[-2000:]
        outs[name] = tmp_path / name
        if name == "cold":
            assert len(list((cache / "fuzzyflight-executables").glob("*.bin"))) >= 2  # the loops and metrics
    import pandas as pd

    ref = pd.read_parquet(outs["fresh"] / "trajectories.parquet")
    for name in ("cold", "warm"):
        assert (outs[name] / "metrics.csv").read_bytes() == (outs["fresh"] / "metrics.csv").read_bytes()
        pd.testing.assert_frame_equal(pd.read_parquet(outs[name] / "trajectories.parquet"), ref, check_exact=True)

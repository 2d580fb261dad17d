"""Seed-001 speed goals: one jitted do-afsmpc control step, the compile time of a closed
loop, and 100 mismatch draws of a 60-s run in one batch.

    python benchmarks/attitude_mpc.py [--draws 100] [--duration 60] [--parts]

Prints µs per control step (median of repeated calls) and its compile time [s], measured in a
child process pinned to one core (``sched_setaffinity``: XLA's CPU runtime otherwise hands the
≈ 260 small kernels of a step between threads, which costs 2–4× on a shared 2-core machine), then
the batch's trace + lower + XLA compile time of its first call (from ``jax.monitoring``) and its
wall time after compile [s], on every core. Goals: ≤ 50 µs, ≤ 5 s, ≤ 5 s. ``--parts`` first prints
the compile time (process CPU seconds, lowering included) of each part of one step."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

if "--step-only" in sys.argv:  # before JAX starts its threads, so that they all inherit it
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})

import jax
import numpy as np

from fuzzyflight import scenarios
from fuzzyflight.core.sim import Batch, simulate_batch
from fuzzyflight.optim import mpc_solve_tv, qp_prepare, qp_solve
from fuzzyflight.quadrotor.attitude import mismatch_plants
from fuzzyflight.runtime.devices import jit  # the library's jit (its XLA options), as the simulator's


def step_time(n_rep: int = 300) -> tuple[float, float]:
    sc = scenarios.load("attitude-disturbance")
    ctrl = sc.controller("do-afsmpc")
    r = sc.reference()
    st = ctrl.init(jax.numpy.zeros(3), r(0.0))
    step = jit(ctrl.step)
    t0 = time.perf_counter()
    comp = step.lower(st, 0.0, jax.numpy.zeros(3), r(0.0), jax.random.key(0)).compile()
    t_compile = time.perf_counter() - t0
    y, rr, key = jax.numpy.array([0.1, -0.1, 0.05]), r(1.0), jax.random.key(1)
    out = comp(st, 1.0, y, rr, key)
    jax.block_until_ready(out)
    ts = []
    for _ in range(n_rep):
        t0 = time.perf_counter()
        jax.block_until_ready(comp(st, 1.0, y, rr, key))
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts) * 1e6), t_compile


def step_time_in_graph(n_steps: int = 1000, n_rep: int = 15) -> tuple[float, float]:
    """µs per do-afsmpc step inside one jitted ``lax.scan`` of ``n_steps`` steps (no per-call
    dispatch of the controller-state pytree, as in a closed loop): (median, min) over the
    repeats. On a shared machine the minimum is the better estimate of the cost."""
    jnp = jax.numpy
    sc = scenarios.load("attitude-disturbance")
    ctrl = sc.controller("do-afsmpc")
    r = sc.reference()
    r1 = r(1.0)
    st = ctrl.init(jnp.zeros(3), r(0.0))

    @jit
    def many(st, y, key):
        def body(s, k):
            s2, u, _ = ctrl.step(s, 1.0, y, r1, k)
            return s2, u

        # the keys of all steps split at once, as the simulator does for a chunk of steps
        return jax.lax.scan(body, st, jax.random.split(key, n_steps))

    y, key = jnp.array([0.1, -0.1, 0.05]), jax.random.key(1)
    jax.block_until_ready(many(st, y, key))
    ts = []
    for _ in range(n_rep):
        t0 = time.perf_counter()
        jax.block_until_ready(many(st, y, key))
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts) / n_steps * 1e6), float(np.min(ts) / n_steps * 1e6)


def _compile_cpu(f, *args) -> float:
    t0 = time.process_time()
    jit(f).lower(*args).compile()
    return time.process_time() - t0


def compile_parts() -> dict[str, float]:
    """CPU seconds to lower and compile each part of one do-afsmpc step, and the whole step."""
    jnp = jax.numpy
    sc = scenarios.load("attitude-disturbance")
    ctrl = sc.controller("do-afsmpc")
    r0 = sc.reference()(0.0)
    st = ctrl.init(jnp.zeros(3), r0)
    est, obs, hor, wgt = ctrl.parts()
    u_max, du_max = ctrl._limits()
    A, B, R = ctrl.ts_model().blended(jnp.zeros(6))

    def mpc(A, B, R, x, up, ref, Np):
        return mpc_solve_tv(
            A,
            B,
            R,
            x,
            up,
            ref,
            Q=jnp.eye(3) * ctrl.q_y,
            W=jnp.eye(3) * ctrl.W,
            Cy=jnp.eye(3, 6),
            S=jnp.eye(3) * ctrl.r_du,
            Nc=ctrl.Nc,
            Np_max=ctrl.Np_max,
            Np=Np,
            u_min=-u_max,
            u_max=u_max,
            du_min=-du_max,
            du_max=du_max,
            warm=st.warm,
        )

    n, m = 3 * ctrl.Nc, 6 * ctrl.Nc
    C = jnp.concatenate([jnp.eye(n), jnp.eye(n)])
    z3 = jnp.zeros(3)
    return {
        "T-S blend": _compile_cpu(lambda x: ctrl.ts_model().blended(x), jnp.zeros(6)),
        "RK4 flow (one state)": _compile_cpu(ctrl._fx, jnp.zeros(6), z3),
        "AUKF step": _compile_cpu(lambda s, y, u: est.step(s, y, ctrl._fx, ctrl._hx, u), st.est, z3, z3),
        "Q-learning step": _compile_cpu(
            lambda s, e, du, k: wgt.step(s, e, du, k), st.weight, z3, z3, jax.random.key(0)
        ),
        "QP alone (PDAS + Goldfarb–Idnani)": _compile_cpu(
            lambda q, l, u: qp_solve(qp_prepare(2.0 * jnp.eye(n), C), q, l, u), jnp.zeros(n), -jnp.ones(m), jnp.ones(m)
        ),
        "MPC (prediction + QP)": _compile_cpu(
            mpc, A, B, R, jnp.zeros(6), z3, jnp.zeros((ctrl.Np_max, 3)), jnp.asarray(6)
        ),
        "whole step": _compile_cpu(ctrl.step, st, 0.0, z3, r0, jax.random.key(0)),
    }


class _CompileClock:
    """Seconds JAX spends tracing, lowering to MLIR and compiling (XLA) while active, from its
    ``jax.monitoring`` duration events."""

    EVENTS = {
        "/jax/core/compile/jaxpr_trace_duration": "trace",
        "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower",
        "/jax/core/compile/backend_compile_duration": "compile",
    }

    def __init__(self):
        self.s = dict.fromkeys(self.EVENTS.values(), 0.0)
        self.on = False
        jax.monitoring.register_event_duration_secs_listener(self._listen)

    def _listen(self, event, duration, **_):
        if self.on and event in self.EVENTS:
            self.s[self.EVENTS[event]] += duration


def batch_time(draws: int, duration: float) -> tuple[float, float, dict[str, float]]:
    """Wall time of the first and of a second batched call, and the first call's
    trace / lower / compile seconds."""
    sc = scenarios.load("attitude-mismatch")
    data = sc.spec.model_dump()
    data["time"]["duration"] = duration
    sc = scenarios.from_dict(data)
    ctrl = sc.controller("do-afsmpc")
    plants = mismatch_plants(draws)
    batch = Batch(seeds=np.arange(draws), plant={k: getattr(plants, k) for k in ("Jxx", "Jyy", "Jzz")})
    plant = sc.true_plant()
    clock = _CompileClock()
    clock.on = True
    t0 = time.perf_counter()
    simulate_batch(plant, ctrl, sc.setup(plant), batch)
    first = time.perf_counter() - t0
    clock.on = False
    t0 = time.perf_counter()
    simulate_batch(plant, ctrl, sc.setup(plant), batch)
    return first, time.perf_counter() - t0, clock.s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--draws", type=int, default=100)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--parts", action="store_true", help="print the compile time of each part first")
    ap.add_argument("--step-only", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.parts:
        for k, v in compile_parts().items():
            print(f"compile {k:36s} {v:6.2f} s CPU")
    if a.step_only:
        us, tc = step_time()
        print(f"do-afsmpc control step (jitted, one call): {us:.1f} µs; step compile {tc:.1f} s   (goal ≤ 5 s)")
        med, low = step_time_in_graph()
        print(f"do-afsmpc control step inside a jitted scan: {med:.1f} µs median, {low:.1f} µs min   (goal ≤ 50 µs)")
        return
    core = min(os.sched_getaffinity(0))
    print(f"-- the step, on core {core} alone (load average {os.getloadavg()[0]:.1f})", flush=True)
    subprocess.run([sys.executable, __file__, "--step-only"], check=True)
    first, again, c = batch_time(a.draws, a.duration)
    total = sum(c.values())
    print(
        f"{a.draws} mismatch draws × {a.duration:.0f} s batched: first call {first:.1f} s, of which trace "
        f"{c['trace']:.2f} + lower {c['lower']:.2f} + XLA compile {c['compile']:.2f} = {total:.1f} s   (goal ≤ 5 s); "
        f"after compile {again:.2f} s   (goal ≤ 5 s)"
    )


if __name__ == "__main__":
    main()

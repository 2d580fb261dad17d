"""Each speed layer of the closed loop against its plain definition (``fuzzyflight.core.closed_loop``).

The fast loop claims the definition's bits for one controller (nested scans, the logged-record
conditional, rolled or unrolled substeps, noise in a kernel of its own, batching hints, key
blocks), for packed logs and checkpointing; for a group of controllers it claims each
controller's run alone to round-off, and ``vmap`` over seeds claims each seed's run.
"""

from __future__ import annotations

import dataclasses

import jax
import numpy as np
import pytest

from fuzzyflight.core.closed_loop import closed_loop, controller_keys
from fuzzyflight.quadrotor.position.short import short_payload
from fuzzyflight.runtime import fast_loop
from fuzzyflight.scenarios import from_dict, load

KEY = jax.random.key(3)


def _shortened(sc, duration):
    plant = sc.true_plant()
    setup = sc.setup(plant)
    T = setup.timing
    return plant, dataclasses.replace(setup, timing=dataclasses.replace(T, n_log=round(duration / T.log_period)))


def _assert_same_bits(a, b):
    assert jax.tree.structure(a) == jax.tree.structure(b)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


_plain = jax.jit(closed_loop)
_fast = jax.jit(fast_loop.closed_loop_one)
# payload on [1, 2) s of a 3-s run: the events act inside the run; noise on every output
PAYLOAD = short_payload(duration=3.0, t_on=1.0, t_off=2.0)

CASES = {
    # n_sub = 10 rolled, n_cpl = 1 (every period logged), no events
    "oscillator": (lambda: load("oscillator-regulation"), "state-feedback", 2.0),
    # n_sub = 1, n_cpl = 10 (the record conditional), mass events, noise
    "quadrotor payload": (lambda: PAYLOAD, "afflc", 3.0),
    # a stochastic controller (key blocks), n_sub = 10 rolled, input disturbance
    "attitude": (lambda: load("attitude-disturbance"), "smpc", 1.0),
}


@pytest.mark.parametrize("case", CASES)
def test_the_fast_loop_gives_the_definitions_bits(case):
    make, name, duration = CASES[case]
    sc = make()
    plant, setup = _shortened(sc, duration)
    ctrl = sc.controller(name)
    ref = _plain(plant, ctrl, setup, KEY)
    assert int(ref["status"]) == 0 and ref["logs"]["t"].shape == (setup.timing.n_log,)
    _assert_same_bits(_fast(plant, ctrl, setup, KEY), ref)


def test_a_failing_run_is_frozen_where_the_definition_freezes_it():
    """Positive feedback: the state leaves |q| ≤ 2; status, t_fail and the frozen logs agree."""
    sc = from_dict(
        {
            "name": "diverges",
            "controllers": ["state-feedback"],
            "time": {"duration": 2.0, "dt": 0.001, "control_period": 0.01},
            "plant": {"name": "damped-oscillator", "params": {"m": 1.0, "c": 0.4, "k": 4.0, "u_max": 50.0}},
            "controller": {"state-feedback": {"K": [[-20.0, -2.0]]}},
            "reference": {"kind": "setpoint", "values": {"q": 0.5}},
            "initial_state": {"q": 1.0},
            "bounds": {"q": [-2.0, 2.0]},
            "noise": {"q": 0.001},
        }
    )
    plant, setup = _shortened(sc, 2.0)
    ctrl = sc.controller("state-feedback")
    ref = _plain(plant, ctrl, setup, KEY)
    assert int(ref["status"]) == 2 and 0.0 < float(ref["t_fail"]) < 2.0
    q = np.asarray(ref["logs"]["x"][:, 0])
    frozen = np.asarray(ref["logs"]["t"]) >= float(ref["t_fail"])
    assert np.all(np.abs(q[~frozen]) <= 2.0) and np.ptp(q[frozen]) == 0.0
    _assert_same_bits(_fast(plant, ctrl, setup, KEY), ref)


@pytest.fixture(scope="module")
def group():
    names = ("smc", "afflc")
    plant, setup = _shortened(PAYLOAD, 3.0)
    ctrls = tuple(PAYLOAD.controller(n) for n in names)
    alone = [_plain(plant, c, setup, KEY) for c in ctrls]
    return plant, setup, ctrls, alone


def test_a_group_of_controllers_gives_each_its_run_alone(group):
    plant, setup, ctrls, alone = group
    together = jax.jit(fast_loop.grouped_closed_loop)(plant, ctrls, setup, KEY)
    for out, ref in zip(together, alone):
        assert int(out["status"]) == int(ref["status"])
        for x, y in zip(jax.tree.leaves(out["logs"]), jax.tree.leaves(ref["logs"])):
            np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-12, atol=1e-12)


def test_packed_logs_unpack_to_the_same_bits(group):
    plant, setup, ctrls, _ = group
    loose = jax.jit(fast_loop.grouped_closed_loop)(plant, ctrls, setup, KEY)
    packed = jax.jit(lambda *a: fast_loop.grouped_closed_loop(*a, packed_logs=True))(plant, ctrls, setup, KEY)
    for c, p, lo in zip(ctrls, packed, loose):
        _assert_same_bits(fast_loop.log_layout(plant, c, setup).unpack(np.asarray(p["logs"])), lo["logs"])


def test_checkpointing_leaves_the_forward_run_unchanged(group):
    plant, setup, ctrls, alone = group
    out = jax.jit(lambda *a: fast_loop.grouped_closed_loop(*a, checkpoint=True))(plant, ctrls[:1], setup, KEY)[0]
    _assert_same_bits(out, alone[0])


def test_a_batch_over_seeds_gives_each_seeds_run(group):
    plant, setup, ctrls, _ = group
    keys = jax.vmap(jax.random.key)(np.arange(3))
    batch = jax.jit(jax.vmap(fast_loop.closed_loop_one, in_axes=(None, None, None, 0)))(plant, ctrls[1], setup, keys)
    for i in range(3):  # vmap batches the arithmetic: round-off, not bits
        ref = _plain(plant, ctrls[1], setup, keys[i])
        for x, y in zip(jax.tree.leaves(jax.tree.map(lambda a: a[i], batch)), jax.tree.leaves(ref)):
            np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-12, atol=1e-12)


def test_controller_keys_are_blocks_of_split_keys():
    """The key schedule written out: block b of a stochastic controller's keys is
    split(fold_in(k_ctrl, b)); the fast loop's bulk Threefry gives these keys (above)."""
    sc = load("attitude-disturbance")
    _, setup = _shortened(sc, 1.0)
    T = setup.timing
    keys = jax.random.key_data(controller_keys(KEY, T, True))
    assert keys.shape[:2] == (T.n_log, T.n_cpl) and T.n_log % T.key_block == 0
    k_ctrl = jax.random.split(KEY)[1]
    b = T.n_log // T.key_block - 1
    block = jax.random.key_data(jax.random.split(jax.random.fold_in(k_ctrl, b), (T.key_block, T.n_cpl)))
    np.testing.assert_array_equal(keys[b * T.key_block :], block)
    assert len({tuple(k) for k in keys.reshape(-1, keys.shape[-1]).tolist()}) == T.n_log * T.n_cpl

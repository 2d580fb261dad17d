"""The written-out Threefry-2x32 (fuzzyflight.runtime.threefry) against the Random123 known-answer
vectors and against jax.random, whose key operations it replaces in the closed loop and in
the Q-learning step."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from fuzzyflight.runtime import threefry as tf

U = np.uint32


@pytest.mark.parametrize(
    "key, count, expected",
    [
        ((0, 0), (0, 0), (0x6B200159, 0x99BA4EFE)),
        ((0xFFFFFFFF, 0xFFFFFFFF), (0xFFFFFFFF, 0xFFFFFFFF), (0x1CB996FC, 0xBB002BE7)),
        ((0x13198A2E, 0x03707344), (0x243F6A88, 0x85A308D3), (0xC4923A9C, 0x483DF7A0)),
    ],
)
def test_threefry2x32_20_known_answers(key, count, expected):
    x0, x1 = tf.threefry2x32(*(jnp.array(v, U) for v in (*key, *count)))
    assert (int(x0), int(x1)) == expected


def _data(keys):
    return np.asarray(jax.random.key_data(keys))


@pytest.mark.parametrize("partitionable", [True, False])  # False: handed to jax.random unchanged
@pytest.mark.parametrize("impl", ["threefry2x32", "rbg"])  # rbg: handed to jax.random unchanged
@pytest.mark.parametrize("seed", [0, 1, 12345, 2**31 - 1])
def test_key_operations_equal_jax_random(seed, impl, partitionable):
    with jax.threefry_partitionable(partitionable):
        _check_against_jax_random(jax.random.key(seed, impl=impl))


def _check_against_jax_random(key):
    for shape in (1, 2, 7, (3, 4)):
        np.testing.assert_array_equal(_data(tf.split(key, shape)), _data(jax.random.split(key, shape)))
    for d in (0, 5, 2**31):
        np.testing.assert_array_equal(_data(tf.fold_in(key, d)), _data(jax.random.fold_in(key, d)))
        traced = jax.jit(tf.fold_in)(key, jnp.int64(d))  # a traced counter, as in the simulator's chunks
        np.testing.assert_array_equal(_data(traced), _data(jax.random.fold_in(key, d)))
    keys = jax.random.split(key, (16, 4))
    np.testing.assert_array_equal(
        tf.bits64(keys), jax.jit(jax.vmap(jax.vmap(lambda k: jax.random.bits(k, (), jnp.uint64))))(keys)
    )
    u = tf.uniform(keys)
    np.testing.assert_array_equal(u, jax.jit(jax.vmap(jax.vmap(jax.random.uniform)))(keys))
    assert u.dtype == jnp.float64 and np.all((u >= 0) & (u < 1))

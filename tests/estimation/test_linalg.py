"""Unrolled small-matrix linear algebra against NumPy/SciPy, single and batched shapes."""

import jax
import jax.numpy as jnp
import numpy as np
import scipy.linalg

from fuzzyflight.estimation._linalg import chol_solve, chol_unrolled, forward_subst, guarded_cholesky, mm, mmt, mv


def _spd(rng, shape, n):
    A = rng.normal(size=shape + (n, n))
    return A @ np.swapaxes(A, -1, -2) + 0.1 * np.eye(n)


@jax.jit  # one compile per shape; eager dispatch of the unrolled code is slower
def _factor_and_solve(P, b):
    L, piv = chol_unrolled(P)
    return L, piv, chol_solve(L, b), forward_subst(L, b[..., 0])


def test_unrolled_cholesky_and_solves_match_scipy_for_any_leading_shape():
    rng = np.random.default_rng(3)
    for shape, n in [((), 1), ((), 6), ((2, 3), 6)]:  # one batched call per shape
        P = _spd(rng, shape, n)
        b = rng.normal(size=shape + (n, 2))
        L, piv, x, w = (np.asarray(a) for a in _factor_and_solve(jnp.asarray(P), jnp.asarray(b)))
        for idx in np.ndindex(*shape):
            Lr = scipy.linalg.cholesky(P[idx], lower=True)
            np.testing.assert_allclose(L[idx], Lr, rtol=1e-12, atol=1e-13)
            np.testing.assert_allclose(piv[idx], np.diag(Lr) ** 2, rtol=1e-12)
            np.testing.assert_allclose(x[idx], np.linalg.solve(P[idx], b[idx]), rtol=1e-9, atol=1e-11)
            np.testing.assert_allclose(
                w[idx], scipy.linalg.solve_triangular(Lr, b[idx][:, 0], lower=True), rtol=1e-10, atol=1e-12
            )
    A, B = rng.normal(size=(2, 4, 3)), rng.normal(size=(2, 3, 5))
    np.testing.assert_allclose(np.asarray(mm(jnp.asarray(A), jnp.asarray(B))), A @ B, rtol=1e-13)
    np.testing.assert_allclose(np.asarray(mmt(jnp.asarray(A), jnp.asarray(A))), A @ np.swapaxes(A, 1, 2), rtol=1e-13)
    np.testing.assert_allclose(
        np.asarray(mv(jnp.asarray(A), jnp.asarray(B[:, :, 0]))), np.einsum("bij,bj->bi", A, B[:, :, 0]), rtol=1e-13
    )


def test_guarded_cholesky_batched_fires_only_on_the_bad_matrix():
    good = np.diag([1.0, 2.0, 3.0])
    bad = np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]])  # indefinite
    P_used, L, fired = jax.jit(lambda P: guarded_cholesky(P, 1e-12, 1e-300))(jnp.asarray(np.stack([good, bad])))
    assert np.asarray(fired).tolist() == [False, True]
    np.testing.assert_allclose(np.asarray(L[0]), np.sqrt(good), rtol=1e-14)
    Pu = np.asarray(P_used)
    np.testing.assert_allclose(np.asarray(L[1]) @ np.asarray(L[1]).T, Pu[1], rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(Pu[1]) > 0)


def test_lapack_factor_gives_the_same_guarded_cholesky_as_the_unrolled_one():
    rng = np.random.default_rng(5)
    good = _spd(rng, (3,), 6)
    indefinite = good[0] - 3.0 * np.linalg.eigvalsh(good[0])[-1] * np.outer(np.eye(6)[0], np.eye(6)[0])
    singular = np.ones((6, 6))  # PSD, rank 1: pivots at round-off, below the floor
    P = jnp.asarray(np.concatenate([good, indefinite[None], singular[None]]))
    f = jax.jit(lambda P, factor: guarded_cholesky(P, 1e-12, 1e-300, factor), static_argnums=1)
    Pu, L, fired = (np.asarray(a) for a in f(P, "unrolled"))
    Pl, Ll, fired_l = (np.asarray(a) for a in f(P, "lapack"))
    assert fired.tolist() == fired_l.tolist() == [False, False, False, True, True]
    np.testing.assert_allclose(Pl, Pu, rtol=0, atol=0)
    np.testing.assert_allclose(Ll, L, rtol=1e-12, atol=1e-12)

"""Unrolled small-matrix linear algebra against NumPy/SciPy, single and batched shapes."""

import jax.numpy as jnp
import numpy as np
import scipy.linalg

from fuzzyflight.estimation._linalg import chol_solve, chol_unrolled, forward_subst, guarded_cholesky, mm, mmt, mv


def _spd(rng, shape, n):
    A = rng.normal(size=shape + (n, n))
    return A @ np.swapaxes(A, -1, -2) + 0.1 * np.eye(n)


def test_unrolled_cholesky_and_solves_match_scipy_for_any_leading_shape():
    rng = np.random.default_rng(3)
    for shape, n in [((), 1), ((), 6), ((4,), 3), ((2, 3), 6)]:
        P = _spd(rng, shape, n)
        b = rng.normal(size=shape + (n, 2))
        L, piv = chol_unrolled(jnp.asarray(P))
        L, piv = np.asarray(L), np.asarray(piv)
        for idx in np.ndindex(*shape):
            Lr = scipy.linalg.cholesky(P[idx], lower=True)
            np.testing.assert_allclose(L[idx], Lr, rtol=1e-12, atol=1e-13)
            np.testing.assert_allclose(piv[idx], np.diag(Lr) ** 2, rtol=1e-12)
            x = np.asarray(chol_solve(jnp.asarray(L[idx]), jnp.asarray(b[idx])))
            np.testing.assert_allclose(x, np.linalg.solve(P[idx], b[idx]), rtol=1e-9, atol=1e-11)
            w = np.asarray(forward_subst(jnp.asarray(L[idx]), jnp.asarray(b[idx][:, 0])))
            np.testing.assert_allclose(w, scipy.linalg.solve_triangular(Lr, b[idx][:, 0], lower=True), rtol=1e-10, atol=1e-12)
    A, B = rng.normal(size=(2, 4, 3)), rng.normal(size=(2, 3, 5))
    np.testing.assert_allclose(np.asarray(mm(jnp.asarray(A), jnp.asarray(B))), A @ B, rtol=1e-13)
    np.testing.assert_allclose(np.asarray(mmt(jnp.asarray(A), jnp.asarray(A))), A @ np.swapaxes(A, 1, 2), rtol=1e-13)
    np.testing.assert_allclose(np.asarray(mv(jnp.asarray(A), jnp.asarray(B[:, :, 0]))), np.einsum("bij,bj->bi", A, B[:, :, 0]), rtol=1e-13)


def test_guarded_cholesky_batched_fires_only_on_the_bad_matrix():
    good = np.diag([1.0, 2.0, 3.0])
    bad = np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]])  # indefinite
    P_used, L, fired = guarded_cholesky(jnp.asarray(np.stack([good, bad])), 1e-12, 1e-300)
    assert np.asarray(fired).tolist() == [False, True]
    np.testing.assert_allclose(np.asarray(L[0]), np.sqrt(good), rtol=1e-14)
    Pu = np.asarray(P_used)
    np.testing.assert_allclose(np.asarray(L[1]) @ np.asarray(L[1]).T, Pu[1], rtol=1e-12)
    assert np.all(np.linalg.eigvalsh(Pu[1]) > 0)

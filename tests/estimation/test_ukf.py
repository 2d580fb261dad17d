"""UKF against FilterPy 2.0.0 (nonlinear), the linear Kalman filter (linear), and the guards."""

import filterpy
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg
from filterpy.kalman import JulierSigmaPoints, KalmanFilter, MerweScaledSigmaPoints, UnscentedKalmanFilter

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.estimation import (
    FLAG_INNOVATION_FACTOR,
    FLAG_POSTERIOR_FACTOR,
    FLAG_PRIOR_FACTOR,
    julier_sigma_points,
    merwe_scaled_sigma_points,
    ukf_init,
    ukf_predict,
    ukf_update,
)

assert filterpy.__version__ == "2.0.0"
DT = 0.1


def f_np(x, dt):  # nonlinear 3-state: damped pendulum with bias
    th, om, b = x
    return np.array([th + dt * om, om + dt * (-9.81 * np.sin(th) - 0.3 * om + b), b])


def f_jx(x, dt):
    th, om, b = x
    return jnp.array([th + dt * om, om + dt * (-9.81 * jnp.sin(th) - 0.3 * om + b), b])


def h_np(x):
    return np.array([np.sin(x[0]) * 2.0, np.sqrt(1.0 + x[1] ** 2), x[0] * x[2]])


def h_jx(x):
    return jnp.array([jnp.sin(x[0]) * 2.0, jnp.sqrt(1.0 + x[1] ** 2), x[0] * x[2]])


@pytest.fixture(scope="module")
def measurements():
    rng = np.random.default_rng(7)
    x = np.array([0.8, 0.0, 0.2])
    zs = []
    for _ in range(40):
        x = f_np(x, DT)
        zs.append(h_np(x) + rng.normal(0, 0.05, 3))
    return np.array(zs)


def _run_filterpy(points, zs):
    kf = UnscentedKalmanFilter(dim_x=3, dim_z=3, dt=DT, hx=h_np, fx=f_np, points=points)
    kf.x = np.array([0.5, 0.1, 0.0])
    kf.P = np.diag([0.3, 0.5, 0.2])
    kf.Q = np.diag([1e-4, 1e-3, 1e-4])
    kf.R = np.eye(3) * 0.05**2
    xs, Ps, xps = [], [], []
    for z in zs:
        kf.predict()
        xps.append(kf.x.copy())
        kf.update(z)
        xs.append(kf.x.copy())
        Ps.append(kf.P.copy())
    return np.array(xps), np.array(xs), np.array(Ps)


def _run_ours(pts, zs):
    Q = jnp.diag(jnp.array([1e-4, 1e-3, 1e-4]))
    R = jnp.eye(3) * 0.05**2

    @jax.jit
    def run(st, zs):
        def body(st, z):
            st = ukf_predict(st, f_jx, Q, pts, DT)
            xp = st.x
            st = ukf_update(st, z, h_jx, R, pts)
            return st, (xp, st.x, st.P, st.flags)

        return jax.lax.scan(body, st, zs)

    st = ukf_init(jnp.array([0.5, 0.1, 0.0]), jnp.diag(jnp.array([0.3, 0.5, 0.2])), pts, 3)
    return run(st, jnp.asarray(zs))[1]


@pytest.mark.parametrize("alpha,beta,kappa", [(0.1, 2.0, 0.0), (1.0, 0.0, 1.0)])
def test_merwe_matches_filterpy(measurements, alpha, beta, kappa):
    xps, xs, Ps = _run_filterpy(MerweScaledSigmaPoints(3, alpha, beta, kappa), measurements)
    xp2, xs2, Ps2, flags = _run_ours(merwe_scaled_sigma_points(3, alpha, beta, kappa), measurements)
    np.testing.assert_allclose(xp2, xps, rtol=0, atol=1e-10)
    np.testing.assert_allclose(xs2, xs, rtol=0, atol=1e-10)
    np.testing.assert_allclose(Ps2, Ps, rtol=0, atol=1e-10)
    assert not np.any(flags)


def test_lapack_factorisation_matches_filterpy_and_the_unrolled_filter(measurements):
    xps, xs, Ps = _run_filterpy(MerweScaledSigmaPoints(3, 0.1, 2.0, 0.0), measurements)
    xp2, xs2, Ps2, flags = _run_ours(merwe_scaled_sigma_points(3, 0.1, 2.0, 0.0, factor="lapack"), measurements)
    np.testing.assert_allclose(xs2, xs, rtol=0, atol=1e-10)
    np.testing.assert_allclose(Ps2, Ps, rtol=0, atol=1e-10)
    _, xs3, Ps3, _ = _run_ours(merwe_scaled_sigma_points(3, 0.1, 2.0, 0.0), measurements)
    np.testing.assert_allclose(xs2, xs3, rtol=0, atol=1e-12)
    assert not np.any(flags)
    with pytest.raises(ConfigError):
        merwe_scaled_sigma_points(3, 0.1, factor="qr")


def test_julier_matches_filterpy(measurements):
    xps, xs, Ps = _run_filterpy(JulierSigmaPoints(3, kappa=2.0), measurements)
    xp2, xs2, Ps2, _ = _run_ours(julier_sigma_points(3, kappa=2.0), measurements)
    np.testing.assert_allclose(xs2, xs, rtol=0, atol=1e-10)
    np.testing.assert_allclose(Ps2, Ps, rtol=0, atol=1e-10)


def test_weights_match_filterpy():
    for n, a, b, k in [(9, 1e-3, 2, 0), (9, 0.1, 2, 0), (9, 0.5, 2, 3 - 9), (6, 0.2, 2, 0)]:
        ref = MerweScaledSigmaPoints(n, a, b, k)
        ours = merwe_scaled_sigma_points(n, a, b, k)
        np.testing.assert_allclose(ours.Wm, ref.Wm, rtol=1e-14)
        np.testing.assert_allclose(ours.Wc, ref.Wc, rtol=1e-14)


def test_linear_system_equals_kalman_filter():
    F = np.array([[1.0, DT], [0.0, 1.0]])
    H = np.array([[1.0, 0.0]])
    Q = np.array([[DT**3 / 3, DT**2 / 2], [DT**2 / 2, DT]]) * 0.1
    R = np.array([[0.04]])
    kf = KalmanFilter(dim_x=2, dim_z=1)
    kf.F, kf.H, kf.Q, kf.R = F, H, Q, R
    kf.x = np.array([0.0, 1.0])
    kf.P = np.eye(2)
    pts = merwe_scaled_sigma_points(2, 0.1, 2.0, 0.0)
    st = ukf_init(jnp.array([0.0, 1.0]), jnp.eye(2), pts, 1)
    Fj, Hj = jnp.asarray(F), jnp.asarray(H)
    pred = jax.jit(lambda s: ukf_predict(s, lambda x: Fj @ x, jnp.asarray(Q), pts))
    upd = jax.jit(lambda s, z: ukf_update(s, z, lambda x: Hj @ x, jnp.asarray(R), pts))
    rng = np.random.default_rng(3)
    for k in range(60):
        z = np.array([0.1 * k + rng.normal(0, 0.2)])
        kf.predict()
        st = pred(st)
        np.testing.assert_allclose(st.x, kf.x, atol=1e-10)
        np.testing.assert_allclose(st.P, kf.P, atol=1e-10)
        kf.update(z)
        st = upd(st, jnp.asarray(z))
        np.testing.assert_allclose(st.x, kf.x, atol=1e-10)
        np.testing.assert_allclose(st.P, kf.P, atol=1e-10)
        np.testing.assert_allclose(st.K, kf.K, atol=1e-10)


def test_guards_keep_P_positive_definite_where_filterpy_raises():
    # Near-exact measurements (R = 1e-14, FilterPy #214/#172) with a vague prior: P - K S K^T
    # loses positive definiteness to round-off and FilterPy's next cholesky raises.
    F = np.array([[1.0, DT], [0.0, 1.0]])
    H = np.array([[1.0, 0.0], [1.0, 1.0]])
    z = H @ np.array([0.3, 0.1])
    kf = UnscentedKalmanFilter(
        dim_x=2,
        dim_z=2,
        dt=DT,
        hx=lambda x: H @ x,
        fx=lambda x, dt: F @ x,
        points=MerweScaledSigmaPoints(2, 0.1, 2.0, 0.0),
    )
    kf.x = np.array([0.5, 0.2])
    kf.P = np.eye(2) * 1e4
    kf.Q = np.zeros((2, 2))
    kf.R = np.eye(2) * 1e-14
    with pytest.raises((np.linalg.LinAlgError, scipy.linalg.LinAlgError)):
        for _ in range(5):
            kf.predict()
            kf.update(z)
    pts = merwe_scaled_sigma_points(2, 0.1, 2.0, 0.0)
    Fj, Hj = jnp.asarray(F), jnp.asarray(H)
    st = ukf_init(jnp.array([0.5, 0.2]), jnp.eye(2) * 1e4, pts, 2)
    pred = jax.jit(lambda s: ukf_predict(s, lambda x: Fj @ x, jnp.zeros((2, 2)), pts))
    upd = jax.jit(lambda s: ukf_update(s, jnp.asarray(z), lambda x: Hj @ x, jnp.eye(2) * 1e-14, pts))
    for _ in range(20):
        st = pred(st)
        assert np.all(np.linalg.eigvalsh(np.asarray(st.P)) > 0)
        assert np.all(np.isfinite(np.asarray(st.L)))
        st = upd(st)
        assert np.all(np.linalg.eigvalsh(np.asarray(st.P)) > 0)
        assert np.all(np.isfinite(st.x))


def test_jitter_guard_fires_and_flags_on_indefinite_covariances():
    from fuzzyflight.core.pytree import replace

    pts = merwe_scaled_sigma_points(2, 0.5)
    st = ukf_init(jnp.zeros(2), jnp.eye(2), pts, 1)
    # a process noise that makes P⁻ indefinite (a user error the filter must survive): jitter fallback
    upd = jax.jit(lambda s, R: ukf_update(s, jnp.array([0.1]), lambda x: x[:1], R, pts))
    st1 = jax.jit(lambda s: ukf_predict(s, lambda x: x, jnp.diag(jnp.array([1.0, -3.0])), pts))(st)
    assert int(st1.flags) & FLAG_PRIOR_FACTOR
    assert np.all(np.linalg.eigvalsh(np.asarray(st1.P)) > 0)
    np.testing.assert_allclose(np.asarray(st1.L @ st1.L.T), np.asarray(st1.P), atol=1e-12)
    # an indefinite prior fed to update: P - K S K^T stays indefinite -> posterior guard
    bad = replace(st, P=jnp.array([[1.0, 0.0], [0.0, -1.0]]))
    st2 = upd(bad, jnp.eye(1))
    assert int(st2.flags) & FLAG_POSTERIOR_FACTOR
    assert np.all(np.linalg.eigvalsh(np.asarray(st2.P)) > 0)
    assert int(st2.n_guard) >= 1
    # an indefinite R makes S indefinite
    st3 = upd(st, -5.0 * jnp.eye(1))
    assert int(st3.flags) & FLAG_INNOVATION_FACTOR
    assert np.all(np.isfinite(np.asarray(st3.x)))


def test_vmap_over_filters_and_config_errors():
    pts = merwe_scaled_sigma_points(3, 0.5)
    st = ukf_init(jnp.zeros(3), jnp.eye(3), pts, 3)
    batch = jax.tree_util.tree_map(lambda a: jnp.stack([a] * 4), st)
    zs = jnp.arange(12.0).reshape(4, 3) * 0.01
    out = jax.jit(
        jax.vmap(
            lambda s, z: ukf_update(ukf_predict(s, f_jx, jnp.eye(3) * 1e-3, pts, DT), z, h_jx, jnp.eye(3) * 0.01, pts)
        )
    )(batch, zs)
    single = jax.jit(
        lambda s, z: ukf_update(ukf_predict(s, f_jx, jnp.eye(3) * 1e-3, pts, DT), z, h_jx, jnp.eye(3) * 0.01, pts)
    )(st, zs[2])
    np.testing.assert_allclose(out.x[2], single.x, atol=1e-13)
    with pytest.raises(ConfigError, match="kappa"):
        merwe_scaled_sigma_points(3, 0.5, 2.0, -3.0)
    with pytest.raises(ConfigError, match="positive definite"):
        ukf_init(jnp.zeros(2), -jnp.eye(2), merwe_scaled_sigma_points(2, 0.5), 1)
    with pytest.raises(ConfigError, match="x0 must be"):
        ukf_init(jnp.zeros(3), jnp.eye(2), merwe_scaled_sigma_points(2, 0.5), 1)


def test_fx_mean_is_the_process_model_of_the_previous_mean(measurements):
    """``fx_mean`` after a predict is f(x̂⁺) of the posterior it started from (FilterPy's own
    fx of its posterior), not the prior mean x⁻ (the mean of the propagated points)."""
    pts = merwe_scaled_sigma_points(3, 0.1, 2.0, 0.0)
    Q, R = jnp.diag(jnp.array([1e-4, 1e-3, 1e-4])), jnp.eye(3) * 0.05**2
    st = ukf_init(jnp.array([0.5, 0.1, 0.0]), jnp.diag(jnp.array([0.3, 0.5, 0.2])), pts, 3)
    np.testing.assert_array_equal(st.fx_mean, st.x)  # before the first predict: x0
    for z in measurements[:5]:
        post = np.asarray(st.x)
        st = ukf_predict(st, f_jx, Q, pts, DT)
        np.testing.assert_allclose(st.fx_mean, f_np(post, DT), rtol=0, atol=1e-14)
        assert np.max(np.abs(np.asarray(st.fx_mean) - np.asarray(st.x))) > 1e-6
        st = ukf_update(st, jnp.asarray(z), h_jx, R, pts)

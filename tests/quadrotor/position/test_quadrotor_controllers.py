"""Controller contracts, the adaptive law's KYP/SPR design and the fuzzy γ(Z) map."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg

from fuzzyflight.core import registry
from fuzzyflight.quadrotor.position import AFFLC, Quadrotor6DOF
from fuzzyflight.scenarios import from_dict

NAMES = ("smc", "flc", "aflc", "afflc")
BASE = dict(
    name="t",
    time=dict(duration=1.0, dt=0.001),
    plant=dict(name="quadrotor-6dof", true_params={"m": 4.0}),
    controllers=list(NAMES),
    reference=dict(kind="helix", order=2),
)


@pytest.mark.parametrize("name", NAMES)
def test_step_is_finite_under_jit_and_vmap(name):
    sc = from_dict(BASE)
    c = sc.controller(name)
    ref = sc.reference()
    y = jnp.zeros(12)
    st = c.init(y, ref(0.0))
    st, u, tel = jax.jit(c.step)(st, 0.0, y, ref(0.0), jax.random.key(0))
    assert u.shape == (4,) and bool(jnp.all(jnp.isfinite(u)))
    assert set(tel) == {s.name for s in c.telemetry_signals}
    ys = (
        jnp.zeros((3, 12))
        .at[:, 0]
        .set(1.0)
        .at[:, 8]
        .set(0.05)
        .at[:, 7]
        .set(0.3)
        .at[:, 2]
        .set(jnp.array([0.999, 0.9995, 1.0]))
    )

    def first_step(yy):
        _, u, tel = c.step(c.init(yy, ref(0.0)), 0.0, yy, ref(0.0), jax.random.key(0))
        return u, tel["U1"]

    us, U1 = jax.jit(jax.vmap(first_step))(ys)
    assert bool(jnp.all(jnp.isfinite(us))) and bool(jnp.all((us >= 0) & (us <= 800.0)))
    # a larger altitude error (lower z) demands more thrust
    assert float(U1[0]) > float(U1[1]) > float(U1[2]) > 0


@pytest.mark.parametrize("name", NAMES)
def test_controllers_see_only_the_nominal_mass(name):
    sc = from_dict(BASE)
    assert float(sc.true_plant().m) == 4.0
    c = sc.controller(name)
    assert float(c.nominal.m) == 2.0
    assert registry.controller(name) is type(c)


@pytest.mark.parametrize("name", ["aflc", "afflc"])
def test_kyp_certificate_of_the_controllers_own_gains(name):
    """The package's certificate (P, Q) for the controller's gains, checked by SciPy's Lyapunov solver,
    and its A matrix checked against the controller's altitude law on the true plant."""
    from fuzzyflight.core.errors import ConfigError

    c = from_dict(BASE).controller(name).with_gains(kp_z=7.0, kd_z=3.0, c1=0.5, c2=1.5)
    A, B, C, P, Q = c.kyp_certificate()
    np.testing.assert_allclose(scipy.linalg.solve_continuous_lyapunov(A.T, -Q), P, rtol=1e-12, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(P) > 0) and np.all(np.linalg.eigvalsh(Q) > 0)
    np.testing.assert_allclose(P @ B, C.T)
    w = np.logspace(-3, 3, 400)
    assert min((C @ np.linalg.solve(1j * wi * np.eye(2) - A, B))[0, 0].real for wi in w) > 0  # SPR
    # A is the error dynamics the controller really produces: at level attitude on a plant of true
    # mass m, e'' = z''_d - (U1/m - g) must equal (A E)[1] - (m_hat - m)/m * w, w = g + z''_d + k_d e' + k_p e
    sc = from_dict(BASE)
    ref = sc.reference()
    r = ref(0.0)
    m_true, g = 4.0, float(c.nominal.g)
    for z, dz in ((0.3, -0.2), (1.4, 0.5)):
        y = jnp.zeros(12).at[2].set(z).at[8].set(dz)
        _, _, tel = c.step(c.init(y, r), 0.0, y, r, jax.random.key(0))
        e, de = float(r["z"]) - z, float(r["dz"]) - dz
        m_hat = float(tel["m_hat"])
        w_reg = g + float(r["d2z"]) + 3.0 * de + 7.0 * e
        e_dd = float(r["d2z"]) - (float(tel["U1"]) / m_true - g)
        assert e_dd == pytest.approx((A @ np.array([e, de]))[1] - (m_hat - m_true) / m_true * w_reg, rel=1e-10)
    with pytest.raises(ConfigError, match="not SPR"):
        c.with_gains(c1=2.0 * 3.0 * 1.5).kyp_certificate()  # c1 > k_d c2


def _gamma_reference(z, z_max=0.5, g_max=2.0, n=201, gaussian=True):
    """Independent numpy Mamdani (min, clip, max, discrete centroid) of quadrotor.md §2.4; output sets
    Gaussian (σ, c) = (0.12, 0), (0.15, 0.4), (0.25, 1) or the piecewise trapezoid/triangle/trapezoid."""
    zn = np.clip(z / z_max, -1, 1)
    mu_in = np.exp(-((zn - np.array([-1, -0.5, 0, 0.5, 1])) ** 2) / (2 * 0.2**2))
    y = np.linspace(0, 1, n)
    trap = lambda a, b, c, d: np.clip(
        np.minimum(
            (y - a) / (b - a) if b > a else 1.0,  # noqa: E731
            (d - y) / (d - c) if d > c else 1.0,
        ),
        0,
        1,
    )
    S = np.where(y <= 0.1, 1.0, np.clip((0.35 - y) / 0.25, 0, 1))
    M = np.clip(np.minimum((y - 0.2) / 0.25, (0.75 - y) / 0.30), 0, 1)
    B = trap(0.55, 0.85, 1.0, 1.0)
    if gaussian:
        S, M, B = (np.exp(-((y - c) ** 2) / (2 * sg**2)) for sg, c in ((0.12, 0.0), (0.15, 0.4), (0.25, 1.0)))
    level = {"S": mu_in[2], "M": max(mu_in[1], mu_in[3]), "B": max(mu_in[0], mu_in[4])}
    agg = np.maximum.reduce([np.minimum(level[k], v) for k, v in (("S", S), ("M", M), ("B", B))])
    return g_max * float(np.sum(y * agg) / np.sum(agg))


@pytest.mark.parametrize("gaussian", [1, 0])
def test_fuzzy_gamma_matches_independent_mamdani_and_its_table(gaussian):
    c = from_dict(BASE).controller("afflc").with_gains(gaussian_out=gaussian)
    z = np.linspace(-0.8, 0.8, 41)
    got = np.asarray(c.gamma_of(z))
    want = np.array([_gamma_reference(v, gaussian=bool(gaussian)) for v in z])
    np.testing.assert_allclose(got, want, atol=2e-5)
    online = AFFLC(**{**c.__dict__, "online_fis": True})
    np.testing.assert_allclose(np.asarray(online.gamma_of(z)), want, atol=1e-10)
    # shape: symmetric in Z, small near zero error, large at |Z| ≥ Z_max
    np.testing.assert_allclose(got, got[::-1], atol=1e-9)
    assert got[20] < 0.4 and got[0] > 1.5


def test_with_gains_rebuilds_the_fuzzy_table():
    c = from_dict(BASE).controller("afflc")
    c2 = c.with_gains(rule_table=[2, 2, 2, 2, 2])
    g = np.asarray(c2.gamma_of(np.array([0.0])))
    assert g[0] > 1.5  # every rule now concludes B
    assert np.asarray(c.gamma_of(np.array([0.0])))[0] < 0.4


def test_quadrotor_plant_registered():
    assert registry.plant("quadrotor-6dof") is Quadrotor6DOF

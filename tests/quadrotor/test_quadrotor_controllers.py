"""Controller contracts, the adaptive law's KYP/SPR design and the fuzzy γ(Z) map."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg

from fuzzyflight import registry
from fuzzyflight.quadrotor.position import AFFLC, Quadrotor6DOF
from fuzzyflight.scenarios import from_dict

NAMES = ("smc", "flc", "aflc", "afflc")
BASE = dict(name="t", time=dict(duration=1.0, dt=0.001), plant=dict(name="quadrotor-6dof", true_params={"m": 4.0}),
            controllers=list(NAMES), reference=dict(kind="helix", order=2))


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
    ys = jnp.zeros((3, 12)).at[:, 0].set(1.0).at[:, 8].set(0.05).at[:, 7].set(0.3).at[:, 2].set(jnp.array([0.999, 0.9995, 1.0]))
    us, U1 = jax.vmap(lambda yy: (lambda o: (o[1], o[2]["U1"]))(
        c.step(c.init(yy, ref(0.0)), 0.0, yy, ref(0.0), jax.random.key(0))))(ys)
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


def test_kyp_spr_condition_gives_lyapunov_certificate():
    """For k_p = k_d = 10 and c1 = c2 = 1 (defaults), P > 0 with AᵀP + PA = −Q < 0 and PB = Cᵀ."""
    kp, kd, c1, c2 = 10.0, 10.0, 1.0, 1.0
    assert 0 < c1 < kd * c2
    A = np.array([[0.0, 1.0], [-kp, -kd]])
    B = np.array([[0.0], [1.0]])
    C = np.array([[c1, c2]])
    # PB = Cᵀ fixes the second column of P: P = [[p11, c1], [c1, c2]]; choose p11 so Q > 0.
    for p11 in np.linspace(0.1, 50.0, 500):
        P = np.array([[p11, c1], [c1, c2]])
        Q = -(A.T @ P + P @ A)
        if np.all(np.linalg.eigvalsh(P) > 0) and np.all(np.linalg.eigvalsh(Q) > 0):
            break
    else:
        pytest.fail("no P found")
    np.testing.assert_allclose(P @ B, C.T)
    # and the strict positive realness of G(s) = C (sI − A)^-1 B on the imaginary axis
    w = np.logspace(-3, 3, 400)
    G = [(C @ np.linalg.solve(1j * wi * np.eye(2) - A, B))[0, 0] for wi in w]
    assert min(g.real for g in G) > 0
    # violating c1 < k_d c2 breaks it
    C_bad = np.array([[kd * c2 * 2, c2]])
    assert min((C_bad @ np.linalg.solve(1j * wi * np.eye(2) - A, B))[0, 0].real for wi in w) < 0
    assert scipy.linalg.issymmetric(P)


def _gamma_reference(z, z_max=0.5, g_max=2.0, n=201):
    """Independent numpy Mamdani (min, clip, max, discrete centroid) of quadrotor.md §2.4."""
    zn = np.clip(z / z_max, -1, 1)
    mu_in = np.exp(-((zn - np.array([-1, -0.5, 0, 0.5, 1])) ** 2) / (2 * 0.2**2))
    y = np.linspace(0, 1, n)
    trap = lambda a, b, c, d: np.clip(np.minimum((y - a) / (b - a) if b > a else 1.0,  # noqa: E731
                                                 (d - y) / (d - c) if d > c else 1.0), 0, 1)
    S = np.where(y <= 0.1, 1.0, np.clip((0.35 - y) / 0.25, 0, 1))
    M = np.clip(np.minimum((y - 0.2) / 0.25, (0.75 - y) / 0.30), 0, 1)
    B = trap(0.55, 0.85, 1.0, 1.0)
    level = {"S": mu_in[2], "M": max(mu_in[1], mu_in[3]), "B": max(mu_in[0], mu_in[4])}
    agg = np.maximum.reduce([np.minimum(level[k], v) for k, v in (("S", S), ("M", M), ("B", B))])
    return g_max * float(np.sum(y * agg) / np.sum(agg))


def test_fuzzy_gamma_matches_independent_mamdani_and_its_table():
    c = from_dict(BASE).controller("afflc")
    z = np.linspace(-0.8, 0.8, 41)
    got = np.asarray(c.gamma_of(z))
    want = np.array([_gamma_reference(v) for v in z])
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

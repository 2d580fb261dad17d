"""Distributions against SciPy, the Latin hypercube's strata, and draws that depend only on
(seed, replicate, path)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import stats

from fuzzyflight.campaign import Campaign
from fuzzyflight.campaign._sampling import make_distribution, noise_seed, uniforms
from fuzzyflight.campaign._spec import ParamSpec

from .conftest import campaign_dict

U = np.linspace(0.001, 0.999, 57)


def dist(**kw):
    return make_distribution("plant.x", ParamSpec(**kw), 4.0, (-np.inf, np.inf), "m", source=None)


def test_inverse_cdfs_equal_scipy():
    np.testing.assert_allclose(dist(dist="uniform", rel=0.25).ppf(U), stats.uniform(3.0, 2.0).ppf(U), rtol=1e-14)
    np.testing.assert_allclose(
        dist(dist="loguniform", low=1e-3, high=10.0).ppf(U), stats.loguniform(1e-3, 10.0).ppf(U), rtol=1e-12
    )
    np.testing.assert_allclose(dist(dist="normal", std=0.5).ppf(U), stats.norm(4.0, 0.5).ppf(U), rtol=1e-12)
    tn = dist(dist="normal", mean=1.0, std=2.0, low=0.0, high=3.0).ppf(U)
    np.testing.assert_allclose(tn, stats.truncnorm(-0.5, 1.0, loc=1.0, scale=2.0).ppf(U), rtol=1e-10)
    ch = dist(dist="choice", values=[5.0, 7.0, 9.0]).ppf(np.array([0.01, 0.34, 0.67, 0.999]))
    np.testing.assert_array_equal(ch, [5.0, 7.0, 9.0, 9.0])
    g = dist(dist="grid", low=1.0, high=100.0, n=3, scale="log")
    np.testing.assert_allclose(g.values, [1.0, 10.0, 100.0])


def test_latin_hypercube_has_one_draw_per_stratum():
    R = 37
    for path in ("plant.m", "controller.pd.kp"):
        u = uniforms(3, path, np.arange(R), R, "lhs")
        assert sorted(np.floor(u * R).astype(int)) == list(range(R))
    a, b = uniforms(3, "plant.m", np.arange(R), R, "lhs"), uniforms(3, "plant.k", np.arange(R), R, "lhs")
    assert abs(stats.spearmanr(a, b).statistic) < 0.5  # independent permutations per dimension
    # random sampling: uniform on (0, 1) (Kolmogorov–Smirnov at 1 %)
    u = uniforms(3, "plant.m", np.arange(2000), 2000, "random")
    assert stats.kstest(u, "uniform").pvalue > 0.01


def test_draws_depend_only_on_seed_replicate_and_path():
    c1 = Campaign.from_dict(campaign_dict())
    d = campaign_dict()
    d["params"] = {"plant.c": {"dist": "uniform", "low": 0.1, "high": 0.9}, **d["params"]}
    c2 = Campaign.from_dict(d)
    local = np.arange(c1.per_case)
    v1, v2 = c1.designs[0].values(local), c2.designs[0].values(local)
    for p in v1:
        np.testing.assert_array_equal(v1[p], v2[p])
    # a subset of runs gets the same values as in the full design, in any order
    sub = np.array([11, 3, 7])
    vs = c1.designs[0].values(sub)
    for p in v1:
        np.testing.assert_array_equal(vs[p], v1[p][sub])
    # every grid point sees the same replicate draws and noise seeds (common random numbers)
    R = c1.spec.runs
    np.testing.assert_array_equal(v1["plant.k"][:R], v1["plant.k"][R:])
    np.testing.assert_array_equal(c1.designs[0].seeds(local)[:R], [noise_seed(7, r) for r in range(R)])
    assert len(set(c1.designs[0].seeds(local[:R]).tolist())) == R
    # another campaign seed, other draws
    c3 = Campaign.from_dict(campaign_dict(seed=8))
    assert not np.any(c3.designs[0].values(local)["plant.k"] == v1["plant.k"])


def test_grid_is_the_full_factorial_design():
    d = campaign_dict(runs=2)
    d["params"] = {
        "controller.pd.kp": {"dist": "grid", "values": [1.0, 2.0, 3.0]},
        "controller.pd.kd": {"dist": "grid", "low": 0.5, "high": 1.0, "n": 2},
        "plant.k": {"dist": "uniform", "rel": 0.1},
    }
    c = Campaign.from_dict(d)
    assert c.per_case == 12 and c.n_runs == 12
    v = c.designs[0].values(np.arange(12))
    got = list(zip(v["controller.pd.kp"][::2], v["controller.pd.kd"][::2]))
    assert got == list(itertools.product([1.0, 2.0, 3.0], [0.5, 1.0]))
    lo, hi = 4.0 * 0.9, 4.0 * 1.1
    assert np.all((v["plant.k"] >= lo) & (v["plant.k"] <= hi))


@pytest.mark.parametrize("sampler", ["random", "lhs"])
def test_samples_respect_bounds(sampler):
    c = Campaign.from_dict(campaign_dict(runs=200, sampler=sampler))
    v = c.designs[0].values(np.arange(c.per_case))
    assert np.all((v["scenario.noise.q"] >= 1e-4) & (v["scenario.noise.q"] <= 1e-2))
    assert np.all((v["plant.k"] >= 3.2) & (v["plant.k"] <= 4.8))
    assert abs(np.mean(v["scenario.events.0.value"]) - 0.5) < 0.03

"""Sugeno (hand computation, simpful), T-S blending, fuzzy basis functions, .fis/TOML round trips, CLI."""

import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import simpful as sf

from fuzzyflight import fuzzy as fz
from fuzzyflight.core.errors import ConfigError, UnknownNameError
from fuzzyflight.quadrotor.position import afflc_gamma  # a real system from a vehicle

from .conftest import tipping

IN = {"L": ("trimf", [0, 0, 10]), "H": ("trimf", [0, 10, 10])}


def _sug(**kw):
    return fz.sugeno(
        [("x", (0, 10), IN), ("y", (0, 10), IN)],
        [("z", (-100, 100), {"c": ("constant", [2.0]), "l": ("linear", [1.5, -0.5, 3.0])})],
        ["if x is L and y is L then z is c", "if x is H or y is H then z is l"],
        **kw,
    )


def test_sugeno_hand_computation():
    x, y = 3.0, 6.0
    w1 = 0.7 * 0.4  # prod AND
    w2 = 0.3 + 0.6 - 0.3 * 0.6  # probor OR
    z2 = 1.5 * x - 0.5 * y + 3.0
    assert float(_sug()(jnp.array([x, y]))) == pytest.approx((w1 * 2 + w2 * z2) / (w1 + w2), abs=1e-12)
    assert float(_sug(defuzz_method="wtsum")(jnp.array([x, y]))) == pytest.approx(w1 * 2 + w2 * z2, abs=1e-12)


@pytest.mark.parametrize("x,y", [(3.0, 6.0), (0.5, 9.5), (8.0, 1.0)])
def test_sugeno_vs_simpful(x, y):
    fs = sf.FuzzySystem(show_banner=False, verbose=False)
    for v in ("x", "y"):
        fs.add_linguistic_variable(
            v,
            sf.LinguisticVariable(
                [sf.TriangleFuzzySet(0, 0, 10, term="L"), sf.TriangleFuzzySet(0, 10, 10, term="H")],
                universe_of_discourse=[0, 10],
            ),
        )
    fs.set_crisp_output_value("c", 2.0)
    fs.set_output_function("l", "1.5*x-0.5*y+3.0")
    fs.add_rules(["IF (x IS L) AND (y IS L) THEN (z IS c)", "IF (x IS H) OR (y IS H) THEN (z IS l)"])
    fs.set_variable("x", x)
    fs.set_variable("y", y)
    ref = fs.Sugeno_inference(["z"])["z"]
    ours = float(_sug(and_method="min", or_method="max")(jnp.array([x, y])))  # simpful: min/max
    assert ours == pytest.approx(ref, abs=1e-9)


def test_ts_grid_sums_to_one_and_blends():
    g = fz.operating_point_grid([[-np.pi / 4, 0, np.pi / 4]] * 2)
    assert g.centers.shape == (9, 2)
    np.testing.assert_allclose(g.centers[1], [-np.pi / 4, 0.0])  # seed-001 table order
    Z = jnp.asarray(np.random.default_rng(0).uniform(-3, 3, (200, 2)))
    mu = jax.vmap(g)(Z)
    np.testing.assert_allclose(mu.sum(-1), 1.0, atol=1e-12)
    assert float(g(jnp.array([0.0, 0.0]))[4]) == pytest.approx(float(jnp.max(g(jnp.zeros(2)))))
    rng = np.random.default_rng(1)
    A, B, R = rng.normal(size=(9, 3, 3)), rng.normal(size=(9, 3, 2)), rng.normal(size=(9, 3))
    x, u, m = rng.normal(size=3), rng.normal(size=2), np.asarray(mu[0])
    ref = sum(m[i] * (A[i] @ x + B[i] @ u + R[i]) for i in range(9))
    np.testing.assert_allclose(fz.blend_local_models(mu[0], A, B, R, x, u), ref, atol=1e-12)
    Ab, Bb = fz.blend(mu[0], A, B)
    np.testing.assert_allclose(Ab @ x + Bb @ u + fz.blend(mu[0], R), ref, atol=1e-12)


def test_fuzzy_basis_definition_and_grad():
    fb = fz.fuzzy_basis_grid([[-1, 0, 1], [-2, 2]], [0.5, 1.0])
    x = jnp.array([0.3, -0.7])
    g = np.exp(-0.5 * (((np.asarray(x) - np.asarray(fb.centers)) / np.asarray(fb.sigmas)) ** 2).sum(-1))
    np.testing.assert_allclose(fb(x), g / g.sum(), atol=1e-14)
    W = jnp.arange(6.0)
    assert float(fz.approximate(W, fb, x)) == pytest.approx(float(W @ (g / g.sum())))
    assert float(fz.xi_sq_norm(fb, x)) == pytest.approx(float(((g / g.sum()) ** 2).sum()))
    f = lambda c: fz.approximate(W, fz.FuzzyBasis(centers=c, sigmas=fb.sigmas), x)  # noqa: E731
    gc = jax.grad(f)(fb.centers)
    h = 1e-6
    e = jnp.zeros_like(fb.centers).at[2, 1].set(h)
    assert float(gc[2, 1]) == pytest.approx(float((f(fb.centers + e) - f(fb.centers - e)) / (2 * h)), abs=1e-7)
    with pytest.raises(ConfigError, match="sigmas must be positive"):
        fz.fuzzy_basis([[0.0]], [0.0])


SYSTEMS = [
    lambda: tipping(),
    lambda: tipping(convention="exact", n_points=26, defuzz_method="bisector", empty="nan"),
    lambda: afflc_gamma(),
    lambda: _sug(),
    lambda: _sug(defuzz_method="wtsum", and_method="min"),
    lambda: fz.mamdani(
        [
            (
                "a",
                (-1.5, 2.25),
                {"n": ("gauss2mf", [0.1234567891234, -0.3, 0.7, 0.2]), "p": ("psigmf", [3.3, -0.1, -2.0, 1.1])},
            )
        ],
        [
            ("u", (0, 1), {"s": ("smf", [0.1, 0.9]), "z": ("zmf", [0.2, 0.6])}),
            ("v", (0, 1), {"b": ("gbellmf", [0.2, 2.0, 0.5])}),
        ],
        ["if a is not n then u is s, v is b (0.3)", "if a is p then u is z"],
        agg_method="probor",
        imp_method="prod",
        clip_inputs=False,
    ),
]


@pytest.mark.parametrize("make", SYSTEMS)
@pytest.mark.parametrize("fmt", ["fis", "toml"])
def test_round_trip_lossless(make, fmt, tmp_path):
    s = make()
    p = fz.save(s, tmp_path / f"sys.{fmt}")
    back = fz.load(p)
    assert jax.tree_util.tree_structure(back) == jax.tree_util.tree_structure(s)
    for a, b in zip(jax.tree_util.tree_leaves(s), jax.tree_util.tree_leaves(back)):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert (fz.to_fis(back) if fmt == "fis" else fz.to_toml(back)) == p.read_text()
    # and across formats
    assert fz.to_fis(fz.from_toml(fz.to_toml(s))) == fz.to_fis(s)


def test_builtin_tipping_is_matlab_fis():
    text = fz.to_fis(fz.load_builtin("tipping"))
    assert "Fuzzyflight" not in text and "MF2='medium':'trimf',[0 13 25]" in text and "1 1, 1 (1) : 2" in text
    assert "tipping" in fz.builtin_names() and "afflc_gamma" not in fz.builtin_names()  # vehicle systems: plugins
    with pytest.raises(UnknownNameError, match="built-in fuzzy system"):
        fz.load_builtin("nope")


def test_afflc_gamma_shape():
    g = afflc_gamma()
    zs = jnp.linspace(-1, 1, 41)
    vals = jax.jit(jax.vmap(g))(zs)
    np.testing.assert_allclose(vals, vals[::-1], atol=1e-12)  # symmetric in |Z|
    assert float(vals[20]) < float(vals[30]) < float(vals[40])  # small near 0, grows with |Z|
    assert float(g(5.0)) == pytest.approx(float(g(1.0)))  # clipped
    from fuzzyflight.core import registry

    shipped = fz.load(registry.fuzzy_system_file("afflc_gamma"))  # the plugin's file is the same system
    np.testing.assert_allclose(vals, fz.evaluate(shipped, zs)[:, 0], atol=1e-12)
    g2 = afflc_gamma(z_max=2.0, gamma_min=1.0, gamma_max=3.0)
    assert float(g2(1.0)) == pytest.approx(1.0 + 2.0 * float(g(0.5)), abs=1e-9)


BAD_FIS = [
    (
        "[System]\nType='mamdani'\nNumInputs=1\nNumOutputs=1\n[Input1]\nName='x'\nRange=[0 1]\nNumMFs=1\nMF1='a':'trimf',[0 1]\n"
        "[Output1]\nName='y'\nRange=[0 1]\nNumMFs=1\nMF1='b':'trimf',[0 0.5 1]\n[Rules]\n1, 1 (1) : 1\n",
        "trimf takes 3 parameters",
    ),
    (
        "[System]\nType='mamdani'\nNumInputs=1\nNumOutputs=1\n[Input1]\nName='x'\nRange=[1 1]\nNumMFs=1\nMF1='a':'trimf',[0 0 1]\n"
        "[Output1]\nName='y'\nRange=[0 1]\nNumMFs=1\nMF1='b':'trimf',[0 0.5 1]\n[Rules]\n1, 1 (1) : 1\n",
        "non-empty universe",
    ),
    (
        "[System]\nType='mamdani'\nNumInputs=1\nNumOutputs=1\n[Input1]\nName='x'\nRange=[0 1]\nNumMFs=1\nMF1='a':'trimf',[0 0 1]\n"
        "[Output1]\nName='y'\nRange=[0 1]\nNumMFs=1\nMF1='b':'trimf',[0 0.5 1]\n[Rules]\n2, 1 (1) : 1\n",
        "refers to term 2",
    ),
    ("[System]\nType='type2'\n[Rules]\n", "unknown FIS type"),
    ("[System]\nType='mamdani'\nNumInputs=2\nNumOutputs=1\n[Rules]\n", r"missing \[Input1\]"),
]


@pytest.mark.parametrize("text,msg", BAD_FIS)
def test_malformed_fis(text, msg, tmp_path):
    p = tmp_path / "bad.fis"
    p.write_text(text)
    with pytest.raises(ConfigError, match=msg) as ei:
        fz.load(p)
    assert "bad.fis" in str(ei.value)


def test_malformed_toml(tmp_path):
    d = fz.to_dict(tipping())
    d["rules"][0] = "if quality is awful then tip is low"
    p = tmp_path / "bad.toml"
    import tomli_w

    p.write_text(tomli_w.dumps(d))
    with pytest.raises(UnknownNameError, match=r"bad.toml: rules\[0\]: unknown term of variable 'quality' 'awful'"):
        fz.load(p)
    d = fz.to_dict(tipping())
    d["system"]["defuzz"] = "centroid"
    p.write_text(tomli_w.dumps(d))
    with pytest.raises(UnknownNameError, match="system.defuzz"):
        fz.load(p)


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "fuzzyflight.cli", *args], cwd=cwd, capture_output=True, text=True)


def test_cli_show_eval(tmp_path, monkeypatch, capsys):
    from fuzzyflight.cli import main

    monkeypatch.chdir(tmp_path)  # in-process (one JAX start); the module entry point is checked below
    fz.save(tipping(), tmp_path / "tip.fis")
    assert main(["fis", "show", "tip.fis", "--plot", "mf.png"]) == 0
    assert "3 rule(s)" in capsys.readouterr().out and (tmp_path / "mf.png").stat().st_size > 1000
    (tmp_path / "in.csv").write_text("service,quality\n9.8,6.5\n0,0\n")
    assert main(["fis", "eval", "tip.fis", "--input", "in.csv", "-o", "out.csv"]) == 0
    rows = (tmp_path / "out.csv").read_text().splitlines()
    assert rows[0] == "quality,service,tip" and float(rows[1].split(",")[2]) == pytest.approx(19.952539, abs=1e-6)
    capsys.readouterr()
    assert main(["fis", "eval", "afflc_gamma", "--grid", "--n", "11", "--plot", "curve.png"]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 12 and (tmp_path / "curve.png").exists()
    assert main(["fis", "eval", "tip.fis", "--grid", "--n", "5", "--plot", "surf.png"]) == 0
    assert (tmp_path / "surf.png").exists()
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    r = _cli("fis", "eval", "tip.fis", "--input", "bad.csv", cwd=tmp_path)
    assert r.returncode == 2 and "lacks input column" in r.stderr and "Traceback" not in r.stderr


def test_rule_firing_plot(tmp_path):
    from fuzzyflight.fuzzy._plot import plot_rule_firing

    assert plot_rule_firing(tipping(), [6.5, 9.8], tmp_path / "r.png").stat().st_size > 1000
    assert plot_rule_firing(_sug(), [3.0, 6.0], tmp_path / "s.png").stat().st_size > 1000

"""Mamdani inference: golden tipping values, random systems against scikit-fuzzy, invariants, errors."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import skfuzzy as skf
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from skfuzzy import control as ctrl

from fuzzyflight import fuzzy as fz
from fuzzyflight.core.errors import ConfigError, UnknownNameError
from fuzzyflight.quadrotor.position import afflc_gamma  # a real system from a vehicle

from .conftest import sk_mf, tipping

X_TIP = jnp.array([6.5, 9.8])


# ---------------------------------------------------------------- golden values (building-blocks.md §1.3)
@pytest.mark.parametrize(
    "convention,n,expected",
    [("exact", 26, 19.857759), ("skfuzzy", 26, 19.847607), ("discrete", 101, 19.952539), ("skfuzzy", 2501, 19.857759)],
)
def test_tipping_golden(convention, n, expected):
    assert float(tipping(convention=convention, n_points=n)(X_TIP)) == pytest.approx(expected, abs=5e-7)


def test_default_is_matlab_101_discrete():
    s = tipping()
    assert (s.convention, s.n_points, s.empty) == ("discrete", 101, "midpoint")
    assert float(fz.load_builtin("tipping")(X_TIP)) == pytest.approx(19.952539, abs=5e-7)


def _sk_tipping(step=1.0):
    q = ctrl.Antecedent(np.arange(0, 11, 1), "quality")
    s = ctrl.Antecedent(np.arange(0, 11, 1), "service")
    t = ctrl.Consequent(np.arange(0, 25 + step / 2, step), "tip")
    q.automf(3)
    s.automf(3)
    t["low"] = skf.trimf(t.universe, [0, 0, 13])
    t["medium"] = skf.trimf(t.universe, [0, 13, 25])
    t["high"] = skf.trimf(t.universe, [13, 25, 25])
    rules = [
        ctrl.Rule(q["poor"] | s["poor"], t["low"]),
        ctrl.Rule(s["average"], t["medium"]),
        ctrl.Rule(s["good"] | q["good"], t["high"]),
    ]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


@pytest.mark.parametrize("method", ["centroid", "bisector", "som", "lom", "mom"])
def test_tipping_defuzzifiers_vs_skfuzzy(method):
    sim = _sk_tipping()
    sim.input["quality"], sim.input["service"] = 6.5, 9.8
    sim.compute()
    tip = (
        sim.ctrl.consequents.__next__() if hasattr(sim.ctrl.consequents, "__next__") else list(sim.ctrl.consequents)[0]
    )
    tip.defuzzify_method = method
    sim2 = ctrl.ControlSystemSimulation(sim.ctrl)
    sim2.input["quality"], sim2.input["service"] = 6.5, 9.8
    sim2.compute()
    ours = float(tipping(convention="skfuzzy", n_points=26, defuzz_method=method)(X_TIP))
    assert ours == pytest.approx(sim2.output["tip"], abs=1e-9)


def test_skfuzzy_tipping_over_input_grid():
    sim = _sk_tipping()
    fis = tipping(convention="skfuzzy", n_points=26)
    q, s = np.meshgrid(np.linspace(0, 10, 9), np.linspace(0, 10, 9))
    pts = np.stack([q.ravel(), s.ravel()], -1)
    ours = np.asarray(jax.jit(fis.__call__)(pts))
    for p, o in zip(pts, ours):
        sim.input["quality"], sim.input["service"] = p
        sim.compute()
        assert o == pytest.approx(sim.output["tip"], abs=1e-9)


# ---------------------------------------------------------------- random systems against scikit-fuzzy
@st.composite
def random_system(draw):
    n_in = draw(st.integers(1, 3))
    n_out = draw(st.integers(1, 2))
    ins = []
    for j in range(n_in):
        n = draw(st.integers(5, 11))
        grid = list(range(n))  # integer universe 0..n-1; input MF corners on the grid (skfuzzy interpolates)
        terms = {}
        for k in range(draw(st.integers(2, 4))):
            kind = draw(st.sampled_from(["trimf", "trapmf"]))
            # strictly increasing corners on the grid: skfuzzy interpolates the sampled MF, which equals the
            # analytic MF only without interior vertical edges
            p = sorted(
                draw(
                    st.lists(
                        st.sampled_from(grid),
                        min_size=3 + (kind == "trapmf"),
                        max_size=3 + (kind == "trapmf"),
                        unique=True,
                    )
                )
            )
            terms[f"t{k}"] = (kind, p)
        ins.append((f"x{j}", (0, n - 1), terms))
    outs = []
    for o in range(n_out):
        lo = draw(st.floats(-5, 0))
        hi = lo + draw(st.floats(1, 10))
        terms = {}
        for k in range(draw(st.integers(2, 5))):
            kind = draw(st.sampled_from(["trimf", "trapmf", "gaussmf", "gbellmf", "sigmf", "gauss2mf"]))
            u = lambda: draw(st.floats(lo, hi, allow_subnormal=False))  # noqa: E731
            if kind in ("trimf", "trapmf"):
                p = sorted(u() for _ in range(3 + (kind == "trapmf")))
            elif kind == "gaussmf":
                p = [draw(st.floats(0.05, 0.5)) * (hi - lo), u()]
            elif kind == "gbellmf":
                p = [draw(st.floats(0.05, 0.5)) * (hi - lo), draw(st.floats(0.5, 3)), u()]
            elif kind == "sigmf":
                p = [draw(st.sampled_from([-1, 1])) * draw(st.floats(0.5, 10)) / (hi - lo), u()]
            else:
                c1, c2 = sorted([u(), u()])
                p = [draw(st.floats(0.05, 0.3)) * (hi - lo), c1, draw(st.floats(0.05, 0.3)) * (hi - lo), c2]
            terms[f"o{k}"] = (kind, p)
        outs.append((f"y{o}", (lo, hi), terms))
    rules = []
    for _ in range(draw(st.integers(1, 6))):
        ante = [0] * n_in
        used = draw(st.lists(st.integers(0, n_in - 1), min_size=1, max_size=n_in, unique=True))
        for j in used:
            t = draw(st.integers(1, len(ins[j][2])))
            ante[j] = -t if draw(st.booleans()) and draw(st.booleans()) else t
        cons = [draw(st.integers(0, len(v[2]))) for v in outs]
        if all(c == 0 for c in cons):
            cons[0] = 1
        rules.append((ante, cons, draw(st.sampled_from([1.0, 1.0, 0.5, 0.8])), draw(st.sampled_from(["and", "or"]))))
    n_points = draw(st.integers(11, 61))
    # inputs on a 1e-3 grid: avoids firing strengths ~1e-55 whose centroid is float noise in both codes
    x = [round(draw(st.floats(-0.5, v[1][1] + 0.5)), 3) for v in ins]
    return ins, outs, rules, n_points, x


def _sk_system(ins, outs, rules, n_points):
    svars = {}
    for name, (lo, hi), terms in ins:
        a = ctrl.Antecedent(np.arange(lo, hi + 1, 1.0), name)
        for t, (kind, p) in terms.items():
            a[t] = sk_mf(kind, p, a.universe)
        svars[name] = a
    for name, (lo, hi), terms in outs:
        c = ctrl.Consequent(np.linspace(lo, hi, n_points), name)
        for t, (kind, p) in terms.items():
            c[t] = sk_mf(kind, p, c.universe)
        svars[name] = c
    srules = []
    for ante, cons, w, conn in rules:
        expr = None
        for (name, _, terms), a in zip(ins, ante):
            if a == 0:
                continue
            term = svars[name][list(terms)[abs(a) - 1]]
            term = ~term if a < 0 else term
            expr = term if expr is None else (expr & term if conn == "and" else expr | term)
        cs = []
        for (name, _, terms), c in zip(outs, cons):
            if c:
                term = svars[name][list(terms)[c - 1]]
                cs.append(term % w if w != 1.0 else term)
        srules.append(ctrl.Rule(expr, cs))
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(srules))


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_system())
def test_random_systems_match_skfuzzy(sysdef):
    ins, outs, rules, n_points, x = sysdef
    fis = fz.mamdani(ins, outs, rules, convention="skfuzzy", n_points=n_points, empty="nan")
    ours = np.asarray(fz.evaluate(fis, jnp.asarray(x)))
    sim = _sk_system(ins, outs, rules, n_points)
    for j, ((name, *_), xi) in enumerate(zip(ins, x)):
        if any(r[0][j] != 0 for r in rules):  # skfuzzy rejects inputs no rule uses
            sim.input[name] = xi
    sim.compute()
    for o, (name, (lo, hi), _) in enumerate(outs):
        if name in sim.output:
            assert ours[o] == pytest.approx(sim.output[name], abs=1e-9)
            assert lo - 1e-12 <= ours[o] <= hi + 1e-12
        else:  # skfuzzy (lenient) drops an output whose aggregate is empty
            assert np.isnan(ours[o])


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(random_system(), st.sampled_from(["min", "prod"]), st.sampled_from(["max", "sum"]))
def test_exact_convention_is_the_continuous_centroid(sysdef, imp, agg):
    """'exact' equals a brute-force trapezoid centroid of the same aggregate on a 200x finer grid."""
    ins, outs, rules, n_points, x = sysdef
    fis = fz.mamdani(
        ins, outs, rules, convention="exact", n_points=n_points, imp_method=imp, agg_method=agg, empty="nan"
    )
    ours = np.asarray(fz.evaluate(fis, jnp.asarray(x)))
    w = np.asarray(fz.rule_firing(fis, jnp.asarray(x)))
    for o, var in enumerate(fis.outputs):
        y = np.linspace(*np.asarray(var.range), n_points)
        fine = np.linspace(y[0], y[-1], (n_points - 1) * 400 + 1)
        agg_mu = np.zeros_like(fine)
        for r, rule in enumerate(fis.rules):
            c = rule.consequent[o]
            if c == 0:
                continue
            mf = var.terms[c - 1]
            m = np.interp(fine, y, sk_mf(mf.kind, np.asarray(mf.params), y))  # interpolant of the sampled MF
            imp_mu = np.minimum(w[r], m) if imp == "min" else w[r] * m
            agg_mu = np.maximum(agg_mu, imp_mu) if agg == "max" else agg_mu + imp_mu
        area = np.trapezoid(agg_mu, fine)
        if area <= 1e-12:
            assert np.isnan(ours[o]) or area > 0
            continue
        ref = np.trapezoid(fine * agg_mu, fine) / area
        assert ours[o] == pytest.approx(ref, abs=1e-5 * (y[-1] - y[0]))


def test_discrete_convention_by_hand():
    fis = tipping(n_points=101, imp_method="prod", agg_method="sum")
    y = np.linspace(0, 25, 101)
    w = np.array([0.0, 0.04, 0.96])  # building-blocks.md §1.3 firing strengths
    mu = sum(wi * skf.trimf(y, p) for wi, p in zip(w, ([0, 0, 13], [0, 13, 25], [13, 25, 25])))
    assert float(fis(X_TIP)) == pytest.approx(np.dot(y, mu) / mu.sum(), abs=1e-12)
    np.testing.assert_allclose(fz.rule_firing(fis, X_TIP), w, atol=1e-12)


def test_probor_and_bsum():
    fis = tipping(or_method="probor", agg_method="probor")
    w = np.asarray(fz.rule_firing(fis, X_TIP))
    assert w[2] == pytest.approx(0.96 + 0.3 - 0.96 * 0.3)
    fis = tipping(or_method="bsum")
    assert float(fz.rule_firing(fis, X_TIP)[2]) == 1.0


def test_empty_aggregate_policy():
    fis = fz.mamdani(
        [("x", (0, 1), {"A": ("trimf", [0, 0, 0.5])})],
        [("y", (2, 4), {"B": ("trimf", [2, 3, 4])})],
        ["if x is A then y is B"],
    )
    assert float(fis(0.9)) == pytest.approx(3.0)  # MATLAB: midpoint of the output range
    assert np.isnan(float(fis.replace(empty="nan")(0.9)))
    assert float(fis.replace(empty="zero")(0.9)) == 0.0
    for conv in ("skfuzzy", "exact"):
        assert float(fis.replace(convention=conv)(0.9)) == pytest.approx(3.0)


@settings(max_examples=20, deadline=None)
@given(
    st.floats(-20, 30),
    st.floats(-20, 30),
    st.sampled_from(["discrete", "skfuzzy", "exact"]),
    st.sampled_from(["centroid", "bisector", "mom", "som", "lom"]),
)
def test_outputs_inside_range(q, s, conv, method):
    v = float(tipping(convention=conv, n_points=26, defuzz_method=method)(jnp.array([q, s])))
    assert 0.0 <= v <= 25.0


def test_multi_output_and_batch_and_jit():
    fis = fz.mamdani(
        [("a", (0, 1), {"L": ("trimf", [0, 0, 1]), "H": ("trimf", [0, 1, 1])})],
        [
            ("u", (0, 1), {"L": ("trimf", [0, 0, 1]), "H": ("trimf", [0, 1, 1])}),
            ("v", (-1, 1), {"N": ("gaussmf", [0.3, -1]), "P": ("gaussmf", [0.3, 1])}),
        ],
        ["if a is L then u is H, v is N", "if a is H then u is L, v is P"],
    )
    xs = jnp.linspace(0, 1, 7)
    out = jax.jit(fz.evaluate)(fis, xs)
    assert out.shape == (7, 2)
    np.testing.assert_allclose(out, jnp.stack([fz.evaluate(fis, x) for x in xs]), atol=1e-12)
    assert out[0, 0] > 0.5 and out[0, 1] < 0 and out[-1, 1] > 0


def test_grad_wrt_inputs_and_parameters():
    fis = afflc_gamma()
    f = lambda z: fis(z)  # noqa: E731
    z, h = 0.37, 1e-6
    assert float(jax.grad(f)(z)) == pytest.approx(float((f(z + h) - f(z - h)) / (2 * h)), rel=1e-5)
    # gradient with respect to the Gaussian width of every input set (pytree leaves)
    g = jax.grad(lambda s: s(z))(fis)
    for k, mf in enumerate(fis.inputs[0].terms):
        e = np.zeros(2)
        e[0] = h

        def with_p(p, k=k):
            terms = list(fis.inputs[0].terms)
            terms[k] = mf.__class__(kind=mf.kind, params=p)
            return fis.replace(
                inputs=(
                    fis.inputs[0].__class__(
                        name="Z", term_names=fis.inputs[0].term_names, range=fis.inputs[0].range, terms=tuple(terms)
                    ),
                )
            )(z)

        fd = (with_p(mf.params + e) - with_p(mf.params - e)) / (2 * h)
        assert float(g.inputs[0].terms[k].params[0]) == pytest.approx(float(fd), abs=1e-6)
    # exact/skfuzzy conventions are differentiable too
    fx = tipping(convention="exact", n_points=26)
    gx = jax.grad(lambda x: fx(x))(jnp.array([6.5, 7.3]))
    fd = (fx(jnp.array([6.5, 7.3 + h])) - fx(jnp.array([6.5, 7.3 - h]))) / (2 * h)
    assert float(gx[1]) == pytest.approx(float(fd), rel=1e-4)


def test_malformed_systems():
    q = {"poor": ("trimf", [0, 0, 5]), "good": ("trimf", [5, 10, 10])}
    with pytest.raises(UnknownNameError, match="unknown term of variable 'q' 'bad'; known: good, poor"):
        fz.mamdani([("q", (0, 10), q)], [("t", (0, 1), q)], ["if q is bad then t is good"])
    with pytest.raises(UnknownNameError, match="unknown variable 'z'"):
        fz.mamdani([("q", (0, 10), q)], [("t", (0, 1), q)], ["if z is poor then t is good"])
    with pytest.raises(ConfigError, match="trimf takes 3 parameters"):
        fz.mamdani([("q", (0, 10), {"a": ("trimf", [0, 1])})], [("t", (0, 1), q)], ["if q is a then t is good"])
    with pytest.raises(ConfigError, match="non-empty universe"):
        fz.mamdani([("q", (5, 5), q)], [("t", (0, 1), q)], ["if q is poor then t is good"])
    with pytest.raises(ConfigError, match="one connective"):
        fz.mamdani(
            [("q", (0, 10), q), ("r", (0, 10), q)],
            [("t", (0, 1), q)],
            ["if q is poor and r is good or q is good then t is good"],
        )
    with pytest.raises(UnknownNameError, match="unknown defuzzification method 'cog'"):
        tipping(defuzz_method="cog")
    with pytest.raises(ConfigError, match="only has min implication"):
        tipping(convention="skfuzzy", imp_method="prod")
    with pytest.raises(ConfigError, match="at least one rule"):
        fz.mamdani([("q", (0, 10), q)], [("t", (0, 1), q)], [])
    with pytest.raises(ConfigError, match="expected inputs with last dimension 2"):
        tipping()(jnp.ones(3))

"""Fuzzy systems learned from data: ANFIS hybrid learning, gradient fitting, Mackey–Glass."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fuzzyflight import fuzzy as fz
from fuzzyflight.core.errors import ConfigError

BELL = {"lo": ("gbellmf", [0.6, 2.0, -0.5]), "hi": ("gbellmf", [0.7, 2.5, 0.6])}


def truth():
    """A first-order Sugeno system: the data below is exactly what it computes."""
    terms = {
        f"r{i}": ("linear", list(p))
        for i, p in enumerate([[1.0, -2.0, 0.5], [0.3, 0.8, -1.0], [-1.5, 0.2, 2.0], [0.7, 1.1, 0.1]], 1)
    }
    return fz.sugeno(
        [("a", (-1, 1), BELL), ("b", (-1, 1), BELL)],
        [("z", (-6, 6), terms)],
        [((1, 1), (1,)), ((1, 2), (2,)), ((2, 1), (3,)), ((2, 2), (4,))],
        name="truth",
    )


def data(n=120, seed=0):
    X = np.random.default_rng(seed).uniform(-1, 1, size=(n, 2))
    return X, np.asarray(truth()(X))


def test_hybrid_recovers_a_representable_system_to_round_off():
    X, y = data()
    start = truth().replace(
        outputs=(
            fz.variable(
                "z", (-6, 6), {f"r{i}": ("linear", [0, 0, 0]) for i in range(1, 5)}, sugeno_output=True, n_inputs=2
            ),
        )
    )
    res = fz.fit(start, X, y, method="hybrid", epochs=1)
    got = np.concatenate([np.asarray(mf.params) for mf in res.fis.outputs[0].terms])
    want = np.concatenate([np.asarray(mf.params) for mf in truth().outputs[0].terms])
    np.testing.assert_allclose(got, want, atol=1e-10)
    assert res.history["train_rmse"].iloc[1] < 1e-12 < res.history["train_rmse"].iloc[0]


def test_hybrid_premise_steps_lower_the_error_of_shifted_sets():
    X, y = data()
    shifted = {"lo": ("gbellmf", [0.9, 2.0, -0.2]), "hi": ("gbellmf", [0.5, 2.5, 0.3])}
    start = fz.sugeno([("a", (-1, 1), shifted), ("b", (-1, 1), shifted)], [truth().outputs[0]], truth().rules)
    res = fz.fit(start, X, y, method="hybrid", epochs=40, learning_rate=0.02)
    h = res.history
    assert h["train_rmse"].min() < 0.5 * h["train_rmse"].iloc[1]  # beyond what least squares alone reaches
    assert res.best_epoch == int(h["train_rmse"].idxmin())


def test_adam_fits_a_mamdani_system_and_the_check_set_picks_the_epoch():
    sets = {"N": ("gaussmf", [0.5, -1.0]), "Z": ("gaussmf", [0.5, 0.0]), "P": ("gaussmf", [0.5, 1.0])}
    out = {"N": ("trimf", [-1.5, -1.0, -0.5]), "Z": ("trimf", [-0.5, 0.0, 0.5]), "P": ("trimf", [0.5, 1.0, 1.5])}
    fis = fz.mamdani(
        [("x", (-1, 1), sets)],
        [("u", (-2, 2), out)],
        ["if x is N then u is N", "if x is Z then u is Z", "if x is P then u is P"],
    )
    x = np.linspace(-1, 1, 81)
    y = 1.6 * np.tanh(2.0 * x)  # steeper than the start system's map
    res = fz.fit(fis, x[::2], y[::2], X_check=x[1::2], y_check=y[1::2], method="adam", epochs=150, learning_rate=0.02)
    h = res.history
    assert h["check_rmse"].min() < 0.5 * h["check_rmse"].iloc[0]
    assert res.best_epoch == int(h["check_rmse"].idxmin())
    kept = np.sqrt(np.mean((np.asarray(res.fis(x[1::2])) - y[1::2]) ** 2))
    assert kept == pytest.approx(h["check_rmse"].min(), rel=1e-9)


def test_fitted_fis_round_trips_through_the_fis_format(tmp_path):
    X, y = data(60)
    start = fz.grid_sugeno(X, y, 2, input_names=("a", "b"), output_name="z")
    res = fz.fit(start, X, y, method="hybrid", epochs=3)
    path = fz.save(res.fis, tmp_path / "fit.fis")
    back = fz.load(path)
    np.testing.assert_array_equal(np.asarray(back(X)), np.asarray(res.fis(X)))
    assert fz.to_fis(back) == fz.to_fis(res.fis)


def test_fit_rejects_bad_input():
    X, y = data(20)
    fis = truth()
    with pytest.raises(ConfigError, match="inputs must be"):
        fz.fit(fis, X[:, :1], y)
    with pytest.raises(ConfigError, match="non-finite"):
        fz.fit(fis, np.where(X > 0.9, np.nan, X), y)
    with pytest.raises(ConfigError, match="both X_check"):
        fz.fit(fis, X, y, X_check=X)
    with pytest.raises(ConfigError, match="unknown fit method"):
        fz.fit(fis, X, y, method="lbfgs")
    with pytest.raises(ConfigError, match="needs Sugeno consequents"):
        fz.fit(fz.load_builtin("tipping"), X, y)


def test_mackey_glass_first_delay_interval_matches_scipy():
    """On [τ, 2τ] the delayed state is the analytic x(t − τ) = 1.2 e^{−0.1 (t − τ)}: an ODE SciPy solves."""
    t, x = fz.mackey_glass(34.0)
    np.testing.assert_allclose(
        x[t <= 17.0 + 1e-9], 1.2 * np.exp(-0.1 * t[t <= 17.0 + 1e-9]), rtol=1e-9
    )  # RK4 truncation

    def f(s, z):
        xd = 1.2 * np.exp(-0.1 * (s - 17.0))
        return 0.2 * xd / (1 + xd**10) - 0.1 * z

    ref = solve_ivp(f, (17.0, 34.0), [1.2 * np.exp(-1.7)], t_eval=t[t >= 17.0 - 1e-9], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(x[t >= 17.0 - 1e-9], ref.y[0], rtol=1e-8)  # O(h⁴), h = 0.1


def test_mackey_glass_integration_is_fourth_order():
    err = []
    for h in (0.1, 0.05, 0.025):
        t, x = fz.mackey_glass(150.0, h=h)
        err.append(x[:: int(round(1 / h))])
    ratio = np.max(np.abs(err[0] - err[1])) / np.max(np.abs(err[1] - err[2]))
    assert 12.0 < ratio < 20.0  # 2^4 = 16


@pytest.mark.slow
def test_mackey_glass_anfis_is_within_half_of_jangs_error_index():
    """Jang (1993): 16 rules, two bell sets per input, 500 training / 500 checking points, NDEI ≈ 0.007."""
    X, y = fz.mackey_glass_dataset()
    start = fz.grid_sugeno(X[:500], y[:500], 2)
    res = fz.fit(start, X[:500], y[:500], X_check=X[500:], y_check=y[500:], method="hybrid", epochs=10)
    e = fz.ndei(y[500:], np.asarray(res.fis(X[500:])))
    assert abs(e - 0.007) < 0.5 * 0.007
    assert len(res.fis.rules) == 16


def test_fis_fit_command_writes_a_fis_that_reproduces_the_data(tmp_path, capsys):
    from fuzzyflight.cli import main

    X, y = data(80)
    start = truth().replace(
        outputs=(
            fz.variable(
                "z", (-6, 6), {f"r{i}": ("linear", [0, 0, 0]) for i in range(1, 5)}, sugeno_output=True, n_inputs=2
            ),
        )
    )
    fz.save(start, tmp_path / "start.fis")
    csv = tmp_path / "data.csv"
    csv.write_text(
        "b,z,a\n" + "".join(f"{float(b)!r},{float(z)!r},{float(a)!r}\n" for (a, b), z in zip(X, y))
    )  # columns by name
    rc = main(
        [
            "fis",
            "fit",
            str(csv),
            "--fis",
            str(tmp_path / "start.fis"),
            "--out",
            str(tmp_path / "fit.fis"),
            "--epochs",
            "2",
            "--check-fraction",
            "0.25",
            "--plot",
            str(tmp_path / "curves.png"),
        ]
    )
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert "60 training rows, 20 checking rows" in cap.out
    fitted = fz.load(tmp_path / "fit.fis")
    np.testing.assert_allclose(np.asarray(fitted(X)), y, atol=1e-9)
    assert (tmp_path / "curves.png").stat().st_size > 0


def test_fis_fit_command_rejects_bad_input(tmp_path, capsys):
    from fuzzyflight.cli import main

    csv = tmp_path / "d.csv"
    csv.write_text("a,b\n0.1,0.2\n")

    def fails(*argv):
        rc = main(["fis", "fit", *map(str, argv)])
        err = capsys.readouterr().err
        assert rc == 2 and err.startswith("fuzzyflight: error:") and "Traceback" not in err
        return err

    assert "lacks input/output column(s) ['quality', 'service', 'tip']" in fails(
        csv, "--fis", "tipping", "--out", tmp_path / "f.fis"
    )
    assert "--out needs a .fis or .toml" in fails(csv, "--fis", "tipping", "--out", tmp_path / "f.txt")
    assert "--check-fraction" in fails(csv, "--fis", "tipping", "--out", tmp_path / "f.fis", "--check-fraction", "1")

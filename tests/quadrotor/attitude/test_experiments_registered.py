"""Seed 001's five registered experiments, run with the options ``reproduce --quick`` gives them
(2 seeds, 6 s) and read back from their folders with ``fuzzyflight.load_results`` (``reproduce
all --quick`` itself is checked end to end in the browser tests): the tables are the statistics
of the runs each experiment writes, one configuration reached by two experiments gives the same
numbers
(the ablations' "full" row is Table 4's do-afsmpc, the α × γ cell at the default gains is that
same controller again), failed runs are counted from the runs' statuses, and every bad option
is refused before anything is simulated."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import fuzzyflight as ff
from fuzzyflight.core.errors import ConfigError
from fuzzyflight.experiments import run_experiment
from fuzzyflight.quadrotor.attitude import _experiments
from fuzzyflight.report.tables import slug
from fuzzyflight.reproduce._reproduce import QUICK_OPTIONS

NAMES = ("attitude-readings", "attitude-horizon", "attitude-mismatch", "attitude-ablations", "attitude-sensitivity")


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    """Each experiment's results folder, read back: ``{name: ExperimentResults}``."""
    out = {}
    for name in NAMES:
        folder, _ = run_experiment(name, tmp_path_factory.mktemp(slug(name)), dict(QUICK_OPTIONS[name]))
        out[name] = ff.load_results(folder)
    return out


def _table(res, start: str) -> pd.DataFrame:
    (t,) = [v for k, v in res.tables.items() if k.startswith(slug(start))]
    return t


def test_ablations_full_row_is_table4_do_afsmpc(reports):
    t4 = _table(reports["attitude-readings"], "Table 4 per reading")
    do = t4[(t4.reading == "torque-samples") & (t4.controller == "do-afsmpc")].set_index("axis")["median"]
    full = _table(reports["attitude-ablations"], "Ablations").set_index("variant").loc["full"]
    for axis in ("roll", "pitch", "yaw"):
        assert full[axis] == pytest.approx(do[axis], rel=1e-12, abs=0)
    # and the ablations change something: not every variant is the full controller
    abl = _table(reports["attitude-ablations"], "Ablations")
    assert abl.total.nunique() > 1


def test_sensitivity_cell_at_the_default_gains_is_the_full_controller(reports):
    cells = _table(reports["attitude-sensitivity"], "α × γ cells")
    runs = reports["attitude-sensitivity"].tables["runs"]
    abl = reports["attitude-ablations"].tables["runs"]
    full = abl[abl.variant == "full"].sort_values("seed").total.to_numpy()
    at_default = runs[(runs["α"] == 0.3) & (runs["γ"] == 0.6)].sort_values("seed").total.to_numpy()
    np.testing.assert_allclose(at_default, full, rtol=1e-9, atol=0)
    # each cell is the median and range of its own runs
    for _, c in cells.iterrows():
        r = runs[(runs["α"] == c["α"]) & (runs["γ"] == c["γ"])].total
        assert (c["median"], c["min"], c["max"]) == pytest.approx((r.median(), r.min(), r.max()), rel=1e-12)
    # the gains reach the controller (in 6 s, α and γ move the RMSE only in its 7th digit: not every
    # cell differs; docs/attitude.md has the 60-s grid)
    assert cells["median"].nunique() > 1


def test_every_table_counts_the_failed_runs_of_its_data(reports):
    for name, res in reports.items():
        runs = res.tables["runs"]
        assert set(runs.status) <= {"completed", "non_finite", "out_of_bounds"}, name
        failed = runs.status != "completed"
        assert runs.t_fail[failed].notna().all() and runs.t_fail[~failed].isna().all(), name
        for stem, table in res.tables.items():
            if stem == "runs" or "failed" not in table:
                continue
            # a per-axis table repeats its group's count on each axis row
            group = [c for c in ("reading", "controller", "horizon", "variant", "α", "γ") if c in table]
            assert table.drop_duplicates(group)["failed"].sum() == failed.sum(), (name, stem)


def test_tables_are_medians_of_the_written_runs(reports):
    t = _table(reports["attitude-horizon"], "Fixed and adaptive horizons")
    runs = reports["attitude-horizon"].tables["runs"]
    for _, row in t.iterrows():
        r = runs[runs.horizon == row.horizon]
        assert len(r) == QUICK_OPTIONS["attitude-horizon"]["seeds"] == row.runs
        assert row.total == pytest.approx(r.total.median(), rel=1e-12)
        assert row.roll == pytest.approx(r.roll.median(), rel=1e-12)
    m = _table(reports["attitude-mismatch"], "Model mismatch")
    draws = reports["attitude-mismatch"].tables["runs"]
    for J in ("Jxx", "Jyy", "Jzz"):
        f = draws[f"{J}_factor"]
        assert f.between(0.8, 1.2).all() and f.nunique() == QUICK_OPTIONS["attitude-mismatch"]["draws"]
    for _, row in m.iterrows():
        r = draws[draws.controller == row.controller][row.axis]
        assert row["median"] == pytest.approx(r.median(), rel=1e-12)


def test_reports_write_figures_and_runs(reports):
    for name, res in reports.items():
        assert res.manifest["figures"], name
        for fig in res.manifest["figures"]:
            assert (res.path / "figures" / f"{fig}.png").stat().st_size > 5_000, (name, fig)
        assert "report.html" in {p.name for p in res.path.iterdir()}


@pytest.mark.parametrize(
    "name, options, message",
    [
        ("attitude-readings", dict(seeds=0), "seeds must be an integer in [1, 64]"),
        ("attitude-readings", dict(names=["attitude-tracking"]), "unknown reading 'attitude-tracking'"),
        ("attitude-readings", dict(names=[]), "names must be a non-empty list"),
        ("attitude-readings", dict(duration=0.3), "duration must be a number of seconds in [1, 600]"),
        ("attitude-horizon", dict(horizons=[3, 3]), "lists a value twice"),
        ("attitude-horizon", dict(horizons=[0]), "Np"),
        ("attitude-horizon", dict(scenario="quadrotor-helix"), "simulates quadrotor-6dof"),
        ("attitude-horizon", dict(scenario="attitude-trackin"), "attitude-tracking"),
        ("attitude-mismatch", dict(draws=True), "draws must be an integer"),
        ("attitude-mismatch", dict(draw_seed=-1), "draw_seed must be an integer"),
        ("attitude-ablations", dict(duration="60"), "duration must be a number"),
        ("attitude-sensitivity", dict(alphas=[0.0]), "alpha"),
        ("attitude-sensitivity", dict(gammas=[1.5]), "gamma"),
        ("attitude-sensitivity", dict(gammas="0.6"), "gammas must be a non-empty list"),
    ],
)
def test_bad_options_are_refused_before_anything_is_simulated(name, options, message, tmp_path, monkeypatch):
    def no_simulation(*a, **k):
        raise AssertionError("simulated before the options were checked")

    monkeypatch.setattr(_experiments, "run_batch", no_simulation)
    with pytest.raises(ConfigError) as e:
        run_experiment(name, tmp_path / "out", options)
    assert message in str(e.value)
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())

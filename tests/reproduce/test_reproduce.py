"""`fuzzyflight reproduce`: the plan of each seed (every registered experiment kept under --quick),
the paper tables with their differences, what a second run into the same folder removes.
``reproduce --quick`` end to end: every seed in ``tests/report/test_render_in_browser.py``
(``reproduce all --quick`` once, each folder checked by ``_reproduced.check_reproduced`` and each
page rendered; the CI's browser step)."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from fuzzyflight.core import registry
from fuzzyflight.core.errors import ConfigError
from fuzzyflight.reproduce import SEEDS, seed_plan, with_differences
from fuzzyflight.reproduce._reproduce import _previous_files, _shortened


def test_every_registered_experiment_of_a_seed_is_in_its_plan_quick_or_not():
    for seed, s in SEEDS.items():
        own = [n for n in registry.experiments() if registry.experiment_hook(n).__module__.startswith(s.package)]
        for quick in (False, True):
            plan = seed_plan(seed, quick)
            names = [i.name for i in plan]
            assert names[: len(s.scenarios)] == list(s.scenarios)
            for n in own:
                if quick and n == "table3":  # tuning: the shipped tuned gains instead, said so
                    tuned = [i for i in plan if i.kind == "tuned"]
                    assert tuned and "not re-tuned" in tuned[0].note
                else:
                    assert n in names, (seed, quick, n)
    with pytest.raises(ConfigError, match="unknown seed 'seed003'; did you mean 'seed00.'"):
        seed_plan("seed003")


def test_differences_are_ours_minus_the_papers_where_both_are_numbers():
    t = pd.DataFrame({"metric": ["a", "b"], "aflc": [1.5, "x"], "aflc paper": [1.0, 2.0], "afflc": [3.0, 4.0]})
    d = with_differences(t)
    assert list(d.columns) == ["metric", "aflc", "aflc paper", "aflc Δ", "afflc"]
    assert d["aflc Δ"].tolist() == [0.5, ""]
    medians = pd.DataFrame({"afflc": ["0.0262 [0.025, 0.027]", "inf [inf, inf]"], "afflc paper": [0.023, "< 3"]})
    assert with_differences(medians)["afflc Δ"].tolist() == [pytest.approx(0.0262 - 0.023, rel=1e-12), ""]
    t4 = pd.DataFrame({"controller": ["smpc"], "axis": ["phi"], "rmse": [0.15], "paper": [0.0412]})
    assert with_differences(t4)["Δ"].iloc[0] == pytest.approx(0.15 - 0.0412, rel=1e-15)


def test_a_shortened_scenario_drops_what_lies_beyond_its_end():
    sc = _shortened("quadrotor-payload-onpath", 35.0)
    assert sc.spec.time.duration == 35.0
    assert all(e.t < 35.0 for e in sc.spec.events)  # the payload's removal at 40 s is left out
    assert sc.spec.events  # its pick-up at 30 s is kept
    for m in sc.spec.metrics:
        assert (m.t_start or 0.0) < 35.0 and (m.t_end is None or m.t_end <= 35.0)
    full = _shortened("quadrotor-payload-onpath", 1e6)
    assert full.spec.time.duration == 60.0


def test_a_second_reproduce_removes_only_the_files_the_first_listed(tmp_path):
    out = tmp_path / "rep"
    (out / "seed002").mkdir(parents=True)
    files = ["index.html", "seed002/report.html"]
    for f in files:
        (out / f).write_text("x")
    (out / "notes.txt").write_text("mine")  # the user's
    listed = [*files, "../outside.txt", "/etc/passwd"]  # never outside the folder
    (out / "manifest.json").write_text(json.dumps({"kind": "reproduce", "files": listed}))
    assert _previous_files(out) == files
    (out / "manifest.json").write_text(json.dumps({"experiment": "gamma-tradeoff", "files": files}))
    assert _previous_files(out) == []  # another command's folder: nothing of it is removed

"""The results folder says exactly what was run: gains as run, versions, seeds, no stale files,
figures only when they apply, every table as CSV/Markdown/LaTeX. In-process, on a 2-s
oscillator scenario."""

from __future__ import annotations

import json
import re
import struct
import tomllib

import numpy as np
import pandas as pd
import pytest

from fuzzyflight.cli import main

OSC = """name = "osc-short"
controllers = ["state-feedback", "pd"]
[time]
duration = 2.0
dt = 0.001
control_period = 0.01
[plant]
name = "damped-oscillator"
params = { m = 1.0, c = 0.4, k = 4.0, u_max = 20.0 }
[controller.state-feedback]
K = [[20.0, 6.0]]
[controller.pd]
kp = 20.0
kd = 6.0
[reference]
kind = "setpoint"
values = { q = 0.5 }
units = { q = "m" }
[initial_state]
q = 1.0
[noise]
q = 0.002
[[metrics]]
kind = "rmse"
signals = ["state.q"]
references = ["ref.q"]
[[metrics]]
kind = "settling_time"
signals = ["state.q"]
references = ["ref.q"]
band = 1.0
band_relative = false
[[metrics]]
kind = "control_energy"
signals = ["input.F"]
"""


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """One run with a gains file for pd, PNG+SVG+PDF at 100 dpi, into a folder holding a previous
    run's manifest and a stale file."""
    tmp = tmp_path_factory.mktemp("res")
    sc = tmp / "osc.toml"
    sc.write_text(OSC)
    gains = tmp / "gains.toml"
    gains.write_text("[controller.pd]\nkp = 12.5\n")
    out = tmp / "out"
    out.mkdir()
    (out / "manifest.json").write_text('{"files": ["stale_figure.png"]}')  # a stale file the previous run wrote
    (out / "stale_figure.png").write_text("old")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("FUZZYFLIGHT_JAX_CACHE", "0")
        rc = main(
            [
                "run",
                str(sc),
                "--gains",
                str(gains),
                "--controllers",
                "state-feedback,pd",
                "--out",
                str(out),
                "--formats",
                "png,svg,pdf",
                "--dpi",
                "100",
                "--noise-seeds",
                "3",
            ]
        )
    assert rc == 0
    return sc, gains, out


def test_manifest_records_gains_as_run_versions_and_seeds(run):
    sc, gains, out = run
    man = json.loads((out / "manifest.json").read_text())
    assert man["gains_file"] == str(gains)
    assert man["gains"]["pd"]["kp"] == 12.5  # from the gains file
    assert man["gains"]["pd"]["kd"] == 6.0  # from the scenario
    assert man["gains"]["state-feedback"]["K"] == [[20.0, 6.0]]
    import fuzzyflight

    assert man["fuzzyflight"] == fuzzyflight.__version__
    assert man["git"] is None or re.fullmatch(r"[0-9a-f]{40}", man["git"]["commit"])
    assert man["noise_seeds"] == [0, 1, 2, 3] and man["seed"] == 0
    assert set(man["files"]) >= {"metrics.csv", "report.html", "figures/tracking.png", "gains.tex"}


def test_no_stale_files_from_the_previous_run(run):
    _, _, out = run
    assert not (out / "stale_figure.png").exists()
    man = json.loads((out / "manifest.json").read_text())
    on_disk = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file() and p.name != "manifest.json")
    assert on_disk == sorted(f for f in man["files"] if f != "manifest.json")
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".out.")]  # no temporary folders left


def test_figures_in_every_format_with_captions_and_only_when_they_apply(run):
    _, _, out = run
    man = json.loads((out / "manifest.json").read_text())
    names = set(man["figures"])
    assert {"tracking", "inputs", "effort_accuracy"} <= names
    assert not any(n.startswith(("gamma", "membership", "telemetry")) for n in names)  # no γ, no telemetry here
    for n in names:
        assert (out / "figures" / f"{n}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert b"<svg" in (out / "figures" / f"{n}.svg").read_bytes()[:400]
        assert (out / "figures" / f"{n}.pdf").read_bytes()[:5] == b"%PDF-"
    html = (out / "report.html").read_text()
    assert html.count("<figcaption>") == len(names)
    assert all(man["figures"][n] and man["figures"][n] in html for n in names)


def _png_width(path) -> int:
    return struct.unpack(">I", path.read_bytes()[16:20])[0]


def test_dpi_sets_the_png_size(run):
    _, _, out = run
    # a figure 6.4 in wide at --dpi 100 is 640 px wide
    assert _png_width(out / "figures" / "tracking.png") == 640


def test_tables_as_csv_markdown_latex_with_notes(run):
    _, _, out = run
    csv = pd.read_csv(out / "metrics_table.csv")
    assert list(csv.columns) == ["metric", "unit", "state-feedback", "pd"]  # no empty column
    md = (out / "metrics_table.md").read_text()
    tex = (out / "metrics_table.tex").read_text()
    assert "| metric | unit | state-feedback | pd |" in md
    assert r"\toprule" in tex and r"\midrule" in tex and r"\bottomrule" in tex
    # the band of ±1 m around the reference is never left: settling time 0 gets a note
    assert csv.set_index("metric").loc["settling_time_q", "pd"] == 0
    assert "never left the settling band" in md and "never left the settling band" in tex
    gains = pd.read_csv(out / "gains.csv")
    row = gains[(gains.controller == "pd") & (gains.gain == "kp")].iloc[0]
    assert float(row.value) == 12.5 and row.changed == "yes"
    html = (out / "report.html").read_text()
    assert "Gains and parameters" in html and "12.5" in html


def test_seed_metrics_batch_matches_single_runs(run):
    """The batched noise seeds equal independent single runs of the same seeds."""
    sc, _, out = run
    from fuzzyflight.core import metrics
    from fuzzyflight.core.sim import simulate
    from fuzzyflight.scenarios import load

    seeds = pd.read_csv(out / "metrics_seeds.csv")
    s = load(str(sc))
    ctrl = s.controller("state-feedback")
    for seed in (0, 2):
        tr = simulate(s.true_plant(), ctrl, s, seed)
        ref = {m.metric: m.value for m in metrics.evaluate(tr, s.spec.metrics)}
        got = seeds[(seeds.controller == "state-feedback") & (seeds.seed == seed)].set_index("metric").value
        for k, v in ref.items():
            assert got[k] == pytest.approx(v, rel=1e-9, abs=1e-12)
    # noise differs between seeds
    rm = seeds[(seeds.controller == "pd") & (seeds.metric == "rmse_q")].value.to_numpy()
    assert len(rm) == 4 and np.ptp(rm) > 0


def test_gains_narrowing_is_announced(tmp_path, capsys):
    sc = tmp_path / "osc.toml"
    sc.write_text(OSC.replace("duration = 2.0", "duration = 0.5"))
    g = tmp_path / "g.toml"
    g.write_text("[controller.pd]\nkp = 3.0\n")
    assert (
        main(["run", str(sc), "--gains", str(g), "--out", str(tmp_path / "o"), "--no-figures", "--noise-seeds", "0"])
        == 0
    )
    outp = capsys.readouterr().out
    assert f"note: running only pd (the controllers in {g})" in outp
    man = json.loads((tmp_path / "o" / "manifest.json").read_text())
    assert list(man["gains"]) == ["pd"] and not list((tmp_path / "o" / "figures").iterdir())


def test_refuses_to_replace_a_folder_that_is_not_a_results_folder(tmp_path, capsys):
    sc = tmp_path / "osc.toml"
    sc.write_text(OSC)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    assert main(["run", str(sc), "--out", str(mine)]) == 2
    assert "holds no fuzzyflight results" in capsys.readouterr().err
    assert (mine / "thesis.tex").read_text() == "precious"


@pytest.mark.parametrize(
    "argv, expect",
    [
        (["--formats", "png,gif"], "--formats 'png,gif': unknown format(s) 'gif'"),
        (["--formats", ""], "--formats '': unknown format(s) ''"),
        (["--dpi", "5"], "--dpi must be an integer in [30, 1200]"),
        (["--noise-seeds", "-1"], "--noise-seeds must be in [0, 64]"),
    ],
)
def test_bad_output_options(tmp_path, capsys, argv, expect):
    sc = tmp_path / "osc.toml"
    sc.write_text(OSC)
    assert main(["run", str(sc), "--out", str(tmp_path / "o"), *argv]) == 2
    assert expect in capsys.readouterr().err and not (tmp_path / "o").exists()


def test_gains_file_written_by_tune_format_round_trips(run):
    """The manifest's gains are valid input for --gains (TOML of [controller.NAME] tables)."""
    import tomli_w

    _, _, out = run
    man = json.loads((out / "manifest.json").read_text())
    text = tomli_w.dumps({"controller": man["gains"]})
    assert tomllib.loads(text)["controller"]["pd"]["kp"] == 12.5


def _figure_bytes(folder):
    return {p.name: p.read_bytes() for p in sorted((folder / "figures").iterdir())}


def test_figures_saved_on_two_cores_equal_the_serial_ones(run, tmp_path, monkeypatch):
    """The figures are shared with a forked child (two cores); the files are the same bytes as
    when one process saves them all (one core: no fork)."""
    from fuzzyflight.experiments import _figures

    sc, gains, out = run
    forks = []
    real = _figures.FigureSaving._fork
    monkeypatch.setattr(_figures.FigureSaving, "_fork", lambda self: forks.append(self.names) or real(self))
    monkeypatch.setenv("FUZZYFLIGHT_JAX_CACHE", "0")
    argv = [
        "run",
        str(sc),
        "--gains",
        str(gains),
        "--controllers",
        "state-feedback,pd",
        "--formats",
        "png,svg,pdf",
        "--dpi",
        "100",
        "--noise-seeds",
        "3",
    ]
    assert main(argv + ["--out", str(tmp_path / "two")]) == 0
    monkeypatch.setattr(_figures.os, "sched_getaffinity", lambda pid: {0})
    assert main(argv + ["--out", str(tmp_path / "one")]) == 0
    assert len(forks) == 1 and len(forks[0]) >= 3  # only the first run forked
    two, one = _figure_bytes(tmp_path / "two"), _figure_bytes(tmp_path / "one")
    assert len(two) >= 9 and two.keys() == one.keys() == _figure_bytes(out).keys()  # 3 figures × 3 formats
    assert [k for k in one if two[k] != one[k]] == []


def test_a_failed_figure_child_loses_nothing(tmp_path, monkeypatch):
    """The child reports every figure it saved; the ones it did not (it failed on one) are saved
    by the parent, so no figure is lost."""
    import os
    import time

    from matplotlib.figure import Figure

    from fuzzyflight.experiments import _figures

    parent = os.getpid()

    def save(self, name):
        if os.getpid() != parent and name == "c":
            raise RuntimeError("drawing failed")
        (tmp_path / name).write_text(str(os.getpid()))

    monkeypatch.setattr(_figures.FigureSaving, "_save", save)
    made = {n: (Figure(), n) for n in "abcdef"}
    saving = _figures.FigureSaving(made, {n: ({}, n) for n in made}, 100, False)
    assert saving.pid
    # the child takes a, b, then fails on c; wait for b however loaded the machine is (the bound
    # only ends a hang: with a 60-s bound, a child not scheduled in time left a and b to the parent)
    deadline = time.monotonic() + 900
    while not (tmp_path / "b").exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert saving.finish() is saving.files
    by = {n: int((tmp_path / n).read_text()) for n in "abcdef"}
    assert by["a"] != parent and by["b"] != parent and by["c"] == parent

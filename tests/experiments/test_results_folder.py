"""Where `run` and `campaign run` write: only into a new, empty or own results folder, only the
files their manifest lists, with the user's umask, checked before simulating; Ctrl-C ends with
one line and leaves every folder as it was."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from fuzzyflight.cli import main
from fuzzyflight.core.errors import ConfigError
from fuzzyflight.experiments import check_output_folder, run_scenario, write_results

SCENARIO = "oscillator-regulation"


@pytest.fixture(scope="module")
def result():
    return run_scenario(SCENARIO)


def _tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def _no_simulation(monkeypatch):
    """Any simulation fails the test: the command must stop before it."""
    import fuzzyflight.experiments as ex

    def boom(*a, **k):
        raise AssertionError("simulated although the output folder is refused")

    monkeypatch.setattr(ex, "run_scenario", boom)


def test_rerun_replaces_only_the_files_its_manifest_lists(result, tmp_path):
    out = tmp_path / "res"
    write_results(result, out, figures=False)
    listed = json.loads((out / "manifest.json").read_text())["files"]
    assert "metrics.csv" in listed and "notes.txt" not in listed
    (out / "notes.txt").write_text("my notes")
    (out / "figures" / "sketch.txt").write_text("mine too")
    (out / "metrics.csv").write_text("stale")  # a file of the previous results: replaced
    manifest = json.loads((out / "manifest.json").read_text())
    (out / "old_table.csv").write_text("from an older version")  # listed by the old manifest only: removed
    manifest["files"].append("old_table.csv")
    (out / "manifest.json").write_text(json.dumps(manifest))
    write_results(result, out, figures=False)
    assert (out / "notes.txt").read_text() == "my notes"
    assert (out / "figures" / "sketch.txt").read_text() == "mine too"
    assert (out / "metrics.csv").read_text().startswith("scenario,controller,metric,value,unit")
    assert not (out / "old_table.csv").exists()
    assert sorted(json.loads((out / "manifest.json").read_text())["files"]) == sorted(listed)
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no temporary folder left


def test_a_file_of_the_user_with_a_results_name_is_not_overwritten(result, tmp_path):
    out = tmp_path / "res"
    write_results(result, out, figures=False)
    manifest = json.loads((out / "manifest.json").read_text())
    manifest["files"].remove("metrics.json")  # so metrics.json is the user's now
    (out / "manifest.json").write_text(json.dumps(manifest))
    (out / "metrics.json").write_text("the user's")
    before = _tree(out)
    with pytest.raises(ConfigError, match="metrics.json is not a file of the previous results"):
        write_results(result, out, figures=False)
    assert _tree(out) == before


@pytest.mark.parametrize("content", [None, "not json", '{"files": ["../../etc/passwd"]}', '{"name": 1}'])
def test_a_foreign_non_empty_folder_is_refused_before_simulating(tmp_path, monkeypatch, capsys, content):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    if content is not None:
        (out / "manifest.json").write_text(content)
    before = _tree(out)
    _no_simulation(monkeypatch)
    assert main(["run", SCENARIO, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"fuzzyflight: error: {out}: is a non-empty folder that holds no fuzzyflight results (no "
        "manifest.json listing its files); refusing to write into it (nothing is deleted), give an "
        "empty or new folder as --out"
    )
    assert _tree(out) == before


@pytest.mark.parametrize(
    "where, message",
    [
        ("/proc/x", "cannot create a folder in /proc: No such file or directory"),
        ("/proc/self/status/x", "cannot create the results folder: /proc/self/status is a file"),
    ],
)
def test_an_output_folder_that_cannot_be_written_is_refused_before_simulating(monkeypatch, capsys, where, message):
    _no_simulation(monkeypatch)
    assert main(["run", SCENARIO, "--out", where]) == 2
    assert capsys.readouterr().err.strip() == f"fuzzyflight: error: {where}: {message}"


def test_replacing_is_announced_before_simulating(result, tmp_path, monkeypatch, capsys):
    import fuzzyflight.experiments as ex

    out = write_results(result, tmp_path / "res", figures=False)

    def interrupted(*a, **k):  # stops the command where the simulation would start
        raise KeyboardInterrupt

    monkeypatch.setattr(ex, "run_scenario", interrupted)
    assert main(["run", SCENARIO, "--out", str(out)]) == 130
    assert (
        f"note: {out}/ holds earlier results: the files its manifest.json lists will be replaced, other files kept"
    ) in capsys.readouterr().out


def test_a_file_as_output_folder_is_refused(tmp_path):
    (tmp_path / "f").write_text("")
    with pytest.raises(ConfigError, match="exists and is not a folder"):
        check_output_folder(tmp_path / "f")


def test_folders_and_files_follow_the_umask(result, tmp_path):
    old = os.umask(0o027)
    try:
        out = write_results(result, tmp_path / "a" / "res", figures=False)
    finally:
        os.umask(old)
    assert (out.stat().st_mode & 0o777, (out / "metrics.csv").stat().st_mode & 0o777) == (0o750, 0o640)
    assert (tmp_path / "a").stat().st_mode & 0o777 == 0o750


def test_campaign_refuses_a_foreign_folder_before_simulating(tmp_path, capsys):
    osc = Path(__file__).parents[1] / "campaign" / "osc-short.toml"
    spec = tmp_path / "c.toml"
    spec.write_text(f'name = "c"\nscenarios = ["{osc}"]\ncontrollers = ["pd"]\nruns = 1\n')
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    assert main(["campaign", "run", str(spec), "--out", str(out), "--quiet"]) == 2
    assert (
        capsys.readouterr()
        .err.strip()
        .endswith(
            "mine: is a non-empty folder that is not a campaign results folder (no campaign.json); refusing to write "
            "into it, give an empty or new folder as --out"
        )
    )
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    (out / "notes.txt").unlink()
    (out / "runs").mkdir()  # what a first start interrupted before its campaign.json leaves: not foreign
    from fuzzyflight.campaign import Campaign, Store

    Store.open(out, Campaign.load(spec))
    assert (out / "campaign.json").is_file()
    old = os.umask(0o027)
    try:
        Store.open(tmp_path / "new" / "store", Campaign.load(spec))
    finally:
        os.umask(old)
    assert [(tmp_path / "new" / p).stat().st_mode & 0o777 for p in ("store", "store/runs")] == [0o750, 0o750]
    assert (tmp_path / "new" / "store" / "campaign.json").stat().st_mode & 0o777 == 0o640
    assert main(["campaign", "run", str(spec), "--out", "/proc/x", "--quiet"]) == 2
    assert "cannot create the campaign results folder" in capsys.readouterr().err


#: runs `fuzzyflight run` in a child process with a hook that interrupts it while the figures
#: are being saved: ``gc`` sends SIGINT from inside a garbage-collector callback (where Python
#: would print "Exception ignored" and drop it), ``group`` sends it to the whole process group
#: (parent and figure-saving child) from the child's first figure, as a terminal's Ctrl-C does;
#: the parent waits in its own first figure until the signal comes, so that the child always gets
#: a figure to save (the two take figures from a shared queue: a fast parent could take them all).
_INTERRUPT = textwrap.dedent("""
    import gc, os, signal, sys, time
    from fuzzyflight.experiments import _figures
    how, parent, armed = sys.argv[1], os.getpid(), [False]

    def in_callback(phase, info):
        if armed[0]:
            armed[0] = False
            os.kill(parent, signal.SIGINT)
            sum(range(10000))  # the signal is taken here, inside the callback

    gc.callbacks.append(in_callback)
    save = _figures.FigureSaving._save

    def hooked(self, name):
        if how == "gc" and os.getpid() == parent:
            armed[0] = True
            gc.collect()
        if how == "group" and os.getpid() != parent:
            os.killpg(0, signal.SIGINT)
        if how == "group" and os.getpid() == parent:
            time.sleep(120)  # ended by the child's SIGINT (KeyboardInterrupt)
        return save(self, name)

    _figures.FigureSaving._save = hooked
    from fuzzyflight.cli import main
    sys.exit(main(["run", "oscillator-regulation", "--out", sys.argv[2], "--noise-seeds", "0"]))
""")


@pytest.mark.parametrize("how", ["gc", "group"])
def test_ctrl_c_ends_with_one_line_and_leaves_the_folder_as_it_was(tmp_path, how):
    out = tmp_path / "res"
    if how == "group":  # a previous results folder, and the user's file in it
        out.mkdir()
        (out / "metrics.csv").write_text("previous")
        (out / "notes.txt").write_text("mine")
        (out / "manifest.json").write_text(json.dumps({"files": ["metrics.csv"]}))
    before = _tree(out) if out.exists() else None
    env = {**os.environ, "FUZZYFLIGHT_JAX_CACHE": "0"}
    p = subprocess.run(
        [sys.executable, "-c", _INTERRUPT, how, str(out)],
        capture_output=True,
        text=True,
        env=env,
        start_new_session=True,
        timeout=900,
    )
    # seen once in CI under load (group): exit 0, nothing on stderr; stdout says how far the run got
    assert (p.returncode, p.stderr) == (130, "fuzzyflight: interrupted\n"), f"stdout: {p.stdout[-500:]!r}"
    assert (_tree(out) if out.exists() else None) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == (["res"] if before else [])
    if before:
        assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "metrics.csv", "notes.txt"]

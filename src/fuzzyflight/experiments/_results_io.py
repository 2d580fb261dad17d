"""The results folder of a scenario run (:func:`write_results`).

Results-folder contract (stable; later features add files, never change these):

- ``metrics.csv``: long format, columns ``scenario,controller,metric,value,unit,status,t_fail``
  (``status``: ``completed``, ``non_finite`` or ``out_of_bounds``; ``t_fail`` [s] the time a
  failed run stopped, empty when it completed; a failed run's values are empty (NaN): the
  metrics of a run that stopped early describe no closed loop);
- ``metrics.json``: the same rows as a list of objects (non-finite values as strings ``"inf"``/``"nan"``);
- ``trajectories.parquet``: one row per logged sample, columns ``controller``, ``t``, then signals;
- ``figures/*.png``;
- ``report.html``: self-contained;
- ``manifest.json``: versions, seed, resolved scenario and its SHA-256, run statuses.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import math
import os
import platform
import sys
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path

from .. import __version__
from ..core.errors import ConfigError
from ..core.provenance import git_state, versions
from ..core.trajectory import save_parquet
from ._checks import MANIFEST, PARTIAL, check_formats, check_output_folder, previous_results
from ._figures import draw_figures
from ._result import RunResult


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def _interrupts_held():
    """Ctrl-C (SIGINT) held back while the block runs and raised when it ends, so that the few
    renames that put a results folder in place are not cut in the middle (main thread only)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: got.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if got:
            raise KeyboardInterrupt


def _put_in_place(tmp: Path, out: Path) -> None:
    """Move the results written in ``tmp`` to ``out``: a rename if ``out`` does not exist, else
    the files the previous manifest lists are replaced (the manifest last), every other file stays."""
    import shutil

    if not out.exists():
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it 0700
        tmp.rename(out)
        return
    new = sorted((p.relative_to(tmp) for p in tmp.rglob("*") if p.is_file()), key=lambda p: p == Path(MANIFEST))
    old = previous_results(out) or []
    clash = [p for p in new if (out / p).exists() and p not in old]
    if clash:
        raise ConfigError(
            f"{clash[0]} is not a file of the previous results (their manifest.json does not list it); "
            f"refusing to replace it, move it or give another --out",
            source=str(out),
        )
    with _interrupts_held():
        for p in old[:-1]:
            if (out / p).is_file() or (out / p).is_symlink():
                (out / p).unlink()
        for p in new:
            (out / p).parent.mkdir(parents=True, exist_ok=True)
            os.replace(tmp / p, out / p)
        for d in sorted({q for p in old for q in p.parents if q != Path(".")}, key=lambda q: -len(q.parts)):
            if (out / d).is_dir() and not any((out / d).iterdir()):
                (out / d).rmdir()
        for p in out.iterdir():  # what an interrupted write (or kill -9) left
            if p.name.startswith(PARTIAL) and p != tmp:
                shutil.rmtree(p, ignore_errors=True)


def manifest(result: RunResult, argv: list[str] | None = None) -> dict:
    """Provenance of a run: versions, git commit, platform, seeds, resolved scenario and hash,
    the gains every controller ran with, statuses."""
    return {
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "fuzzyflight": __version__,
        "git": git_state(),
        "versions": versions(),
        "platform": platform.platform(),
        "command": argv if argv is not None else sys.argv,
        "seed": result.seed,
        "noise_seeds": result.seeds,
        "scenario_source": result.scenario.source,
        "scenario_sha256": result.scenario.digest(),
        "scenario": result.scenario.resolved(),
        "gains_file": result.gains_source,
        "gains": result.gains(),
        "controllers": {
            n: {"status": tr.status.name, "t_fail": None if tr.completed else tr.t_fail}
            for n, tr in result.trajectories.items()
        },
    }


def _json_value(v: float) -> float | str:
    return v if math.isfinite(v) else str(v)


def write_results(
    result: RunResult,
    out: str | Path,
    *,
    argv: list[str] | None = None,
    figures: bool = True,
    formats: str | Iterable[str] = ("png",),
    dpi: int = 200,
    progress: bool = False,
) -> Path:
    """Write the results folder (see the module docstring for its contract). Returns its path.

    Everything is written under a temporary name first (in ``out`` if it exists, else next to
    it) and then put in place (:func:`_put_in_place`): a new folder by one rename (with the
    permissions of the user's umask); into a previous results folder (one with a fuzzyflight
    ``manifest.json``) by replacing the files its manifest lists, keeping every other file (a
    user's ``notes.txt``); any other non-empty folder is refused (:func:`check_output_folder`).
    Interrupted (Ctrl-C), it leaves the folder as it was.
    """
    import shutil

    from ..core.progress import progress_bar
    from ..report.tables import write_table

    fmts = check_formats(formats, dpi)
    out = check_output_folder(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=PARTIAL, dir=out if out.is_dir() else out.parent))
    saving = None
    try:
        (tmp / "figures").mkdir()
        saving = draw_figures(result, tmp / "figures", fmts, dpi, progress) if figures else None
        t_files = time.perf_counter()
        with progress_bar(2 + len(result.tables), "writing results", enabled=progress) as bar:
            result.metrics.to_csv(tmp / "metrics.csv", index=False)
            records = [
                {**r, "value": _json_value(r["value"]), "t_fail": None if math.isnan(r["t_fail"]) else r["t_fail"]}
                for r in result.metrics.to_dict(orient="records")
            ]
            (tmp / "metrics.json").write_text(json.dumps(records, indent=1))
            write_table(result.metrics_table(), f"Metrics, {result.scenario.name}", tmp, "metrics_table")
            write_table(result.gains_table(), "Gains", tmp, "gains")
            if result.seed_metrics is not None and len(result.seeds) > 1:
                result.seed_metrics.to_csv(tmp / "metrics_seeds.csv", index=False)
            bar.advance("metrics")
            save_parquet(list(result.trajectories.values()), tmp / "trajectories.parquet")
            bar.advance("trajectories")
            for title, df in result.tables.items():
                from ..report.tables import slug

                name = slug(title)
                write_table(df, title, tmp, name if name.startswith("table") else f"table_{name}")
                bar.advance(title)
        t_saving = time.perf_counter()
        figs = saving.finish() if saving is not None else {}  # the figures the child has not saved yet
        t_report = time.perf_counter()
        from ..report import render_report

        render_report(result, figs, tmp / "report.html")
        result.timings["write_files"] = t_saving - t_files + time.perf_counter() - t_report
        if saving is not None:
            result.timings["save_figures"] = t_report - t_saving
        (tmp / MANIFEST).write_text(
            json.dumps(
                {
                    **manifest(result, argv),
                    "timings_s": {k: round(v, 3) for k, v in result.timings.items()},
                    "figures": {n: c for n, (_, c) in figs.items()},
                    "files": sorted(str(p.relative_to(tmp)) for p in tmp.rglob("*") if p.is_file()),
                },
                indent=1,
                default=str,
            )
        )
        _put_in_place(tmp, out)
    except BaseException:
        if saving is not None:
            saving.reap(kill=True)
        raise
    finally:
        if saving is not None:
            saving.reap()
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return out

"""``fuzzyflight reproduce``: every experiment of a seed paper, one report per seed and an index.

A seed's plan is its scenarios that carry a paper table (run as ``fuzzyflight run`` does:
:func:`~fuzzyflight.experiments.run_scenario`, :func:`~fuzzyflight.experiments.write_results`)
and every experiment its plugin registers (:func:`~fuzzyflight.experiments.run_experiment`),
found in the registry by the package that defines it. ``quick`` shortens the runs and the draws
but keeps every item; an experiment that tunes is replaced there by the tuned gains the plugin
ships, and the report says so. The output folder::

    OUT/index.html, index.md                 every seed, what ran, how long, what is not reproduced
    OUT/SEED/report.html                     self-contained: the paper's tables (ours, the paper's,
                                             the difference) and the headline figures first
    OUT/SEED/tables/NAME.{csv,md,tex}        every table of the report
    OUT/SEED/figures/NAME.{png,svg}          every figure of the report
    OUT/SEED/ITEM/                           each run's or experiment's own results folder
"""

from __future__ import annotations

import dataclasses
import html
import json
import math
import re
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from ..core.errors import ConfigError

__all__ = ["SEEDS", "Seed", "reproduce", "seed_plan", "with_differences"]


@dataclasses.dataclass(frozen=True)
class Seed:
    """A seed paper: its plugin package, the scenarios that carry its tables, the docs page."""

    title: str
    package: str
    plant: str
    scenarios: tuple[str, ...]
    doc: str
    assumptions: str
    #: what the paper has that no run reproduces, said in the report
    not_reproduced: tuple[str, ...]
    #: the quick length of its scenarios [s]
    quick_duration: float


SEEDS: dict[str, Seed] = {
    "seed000": Seed(
        title="Seed 000: quadrotor position control (AFFLC)",
        package="fuzzyflight.quadrotor.position",
        plant="quadrotor-6dof",
        scenarios=("quadrotor-payload-onpath", "quadrotor-payload"),
        doc="docs/seed000.md, docs/quadrotor.md",
        assumptions="docs/assumptions.md, sections 'Quadrotor (seed 000)' and 'Seed 000, second/third pass'",
        not_reproduced=(
            "The paper's equations and figures were lost in extraction: the figures here are ours, "
            "drawn from the runs, with nothing of the paper's to set them against.",
            "Table 2: the paper's values come from a model and gains it does not state; the differences "
            "are argued row by row in docs/quadrotor.md (§5, §9.5).",
        ),
        quick_duration=45.0,  # the payload's metric windows end at 45 s
    ),
    "seed001": Seed(
        title="Seed 001: quadrotor attitude (DO-AFSMPC)",
        package="fuzzyflight.quadrotor.attitude",
        plant="quadrotor-attitude",
        scenarios=("attitude-disturbance", "attitude-tracking"),
        doc="docs/seed001.md, docs/attitude.md",
        assumptions="docs/assumptions.md, section 'Seed 001 (attitude)'",
        not_reproduced=(
            "Table 4: smpc and afsmpc are 2.4–4.6 times the paper's RMSE; the paper's disturbance "
            "injection, units and initial state are not given (docs/attitude.md, 'Readings of the disturbance').",
            "The ablations and the α × γ sensitivity (full length) find no ingredient of the adaptive part worth "
            "more than the spread between seeds, and no optimum of α, γ; with the seed's shrinking horizon "
            "do-afsmpc loses 11 of 50 inertia draws, where the paper reports it robust (docs/attitude.md).",
        ),
        quick_duration=6.0,
    ),
    "seed002": Seed(
        title="Seed 002: flexible air-breathing hypersonic vehicle (FAHV)",
        package="fuzzyflight.hypersonic",
        plant="fahv",
        scenarios=(
            "hypersonic-square-case1",
            "hypersonic-square-case2",
            "hypersonic-square-case3",
            "hypersonic-step",
            "hypersonic-step-elevator",
        ),
        doc="docs/seed002.md, docs/hypersonic.md",
        assumptions="docs/assumptions.md, section 'Seed 002 (hypersonic)'",
        not_reproduced=(
            "The paper's tables and figures were lost; its results survive as sentences, so no number of "
            "ours has a paper value to be compared with (docs/hypersonic.md, 'Results against the seed's figures').",
            "Case 3 ('can't track' without the auxiliary systems) is not reproduced: the loop without them "
            "still tracks in case 1's limits.",
        ),
        quick_duration=20.0,
    ),
}

#: Options of the registered experiments under ``--quick`` (shorter runs, fewer draws, every item kept).
QUICK_OPTIONS: dict[str, dict[str, Any]] = {
    "gamma-tradeoff": dict(seeds=2, gammas=[0.5, 1.0, 2.0], duration=6.0, t_on=2.0, t_off=5.0, std_window=[0.5, 2.0]),
    "benchmark-quadrotor": dict(quick=True, runs=2, controllers=["smc", "afflc"]),
    # seed 001: every batch of 2 runs of 6 s (the seed's quick length), so that the batches of one
    # controller share one compiled closed loop: the torque readings, attitude-mismatch, the ablations and
    # the α × γ cells run on the three programs of attitude-disturbance, the horizons add two (attitude-tracking)
    "attitude-readings": dict(
        seeds=2, duration=6.0, names=["attitude-disturbance", "attitude-disturbance-torque-seconds-onref"]
    ),
    "attitude-horizon": dict(seeds=2, duration=6.0, horizons=[3, 10]),
    "attitude-mismatch": dict(draws=2, duration=6.0),
    "attitude-ablations": dict(seeds=2, duration=6.0),
    "attitude-sensitivity": dict(seeds=2, duration=6.0, alphas=[0.3, 0.7], gammas=[0.6, 0.9]),
}
#: Experiments that tune: under ``--quick`` the plugin's shipped tuned gains are run instead.
TUNING = ("table3",)


@dataclasses.dataclass
class Item:
    """One thing a seed's report runs: a scenario or a registered experiment."""

    kind: str  # "scenario" | "experiment" | "tuned"
    name: str
    run: Callable[[Path], dict]
    note: str = ""


def _shortened(name: str, duration: float):
    """Scenario ``name`` ended at ``duration`` [s] (a multiple of its log period): the events
    after the end left out, the metric windows that start after it left out, the others ended
    at the end at the latest."""
    from ..scenarios import from_dict, load

    sc = load(name)
    d = sc.resolved()
    t = d["time"]
    if duration >= t["duration"]:
        return sc
    log = t.get("log_period") or t["dt"]
    t["duration"] = round(math.floor(duration / log + 1e-9) * log, 12)
    end = t["duration"]
    d["events"] = [e for e in d.get("events") or [] if e.get("t", 0.0) < end]
    metrics = []
    for m in d.get("metrics") or []:
        if (m.get("t_start") or 0.0) >= end:
            continue
        if m.get("t_end") is not None and m["t_end"] > end:
            m["t_end"] = end
        metrics.append(m)
    d["metrics"] = metrics
    return from_dict(d, source=f"{sc.source} (first {end:g} s)")


def _scenario_item(seed: str, name: str, quick: bool, gains_file: str | None = None) -> Item:
    def run(folder: Path) -> dict:
        from ..experiments import load_gains, run_scenario, write_results
        from ..scenarios import load

        sc = _shortened(name, SEEDS[seed].quick_duration) if quick else load(name)
        gains = load_gains(gains_file) if gains_file else None
        ctrls = [c for c in sc.spec.controllers if c in gains] if gains else None
        res = run_scenario(sc, ctrls, gains=gains, gains_source=gains_file, noise_seeds=1 if quick else 7)
        write_results(res, folder, formats=("png", "svg"), dpi=110, argv=["fuzzyflight", "reproduce"])
        manifest = json.loads((folder / "manifest.json").read_text())
        return dict(
            tables=dict(res.tables),
            figures={n: folder / "figures" / f"{n}" for n in manifest.get("figures", {})},
            captions=manifest.get("figures", {}),
            failed=[f"{c} seed {s}: {st} at t = {tf:.3f} s" for c, s, st, tf in res.failures()],
            duration=sc.spec.time.duration,
        )

    kind = "tuned" if gains_file else "scenario"
    note = f"with the tuned gains the plugin ships ({Path(gains_file).name}), not re-tuned" if gains_file else ""
    return Item(kind, name + (" (tuned gains)" if gains_file else ""), run, note)


def _experiment_item(name: str, quick: bool) -> Item:
    def run(folder: Path) -> dict:
        import inspect

        from ..core import registry
        from ..experiments import run_experiment

        known = set(inspect.signature(registry.experiment_hook(name)).parameters)
        options = {k: v for k, v in QUICK_OPTIONS.get(name, {}).items() if k in known} if quick else {}
        if "quiet" in known:
            options["quiet"] = True
        _, rep = run_experiment(name, folder, options, argv=["fuzzyflight", "reproduce"], dpi=110)
        figures = {}
        (folder / "svg").mkdir(exist_ok=True)
        for fname, (fig, _) in rep.figures.items():
            fig.savefig(folder / "svg" / f"{fname}.svg", metadata={"Date": None})
            figures[fname] = folder / "figures" / fname
        return dict(
            tables=dict(rep.tables),
            figures=figures,
            captions={n: c for n, (_, c) in rep.figures.items()},
            failed=[],
            svg_folder=folder / "svg",
        )

    return Item("experiment", name, run)


def seed_plan(seed: str, quick: bool = False) -> list[Item]:
    """What ``reproduce`` runs for ``seed``: its scenarios, then every experiment its plugin registers."""
    from ..core import registry

    if seed not in SEEDS:
        from ..core.errors import UnknownNameError

        raise UnknownNameError("seed", seed, [*SEEDS, "all"])
    s = SEEDS[seed]
    items = [_scenario_item(seed, n, quick) for n in s.scenarios]
    for name in registry.experiments():
        if not registry.experiment_hook(name).__module__.startswith(s.package):
            continue
        if name in TUNING and quick:
            try:
                gains = str(registry.tuned_gains_file(s.plant))
            except ConfigError:
                gains = None
            if gains:
                items.append(_scenario_item(seed, s.scenarios[0], quick, gains))
            continue
        items.append(_experiment_item(name, quick))
    return items


def with_differences(df: pd.DataFrame) -> pd.DataFrame:
    """A paper table with a difference column after each pair of ours and the paper's: ``X`` and
    ``X paper`` get ``X Δ`` (ours − paper), ``... rmse, paper`` get ``Δ``; a cell ``median [min,
    max]`` counts as its median; blank where either is not a finite number (``< 3``, ∞, missing)."""

    def num(v) -> float:
        """A number, or the median of a ``median [min, max]`` cell; NaN for text (``< 3``)."""
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return float(v)
        m = re.match(r"\s*([-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?)(\s*\[.*\])?\s*$", str(v))
        return float(m.group(1)) if m else math.nan

    out = df.copy()
    cols = list(df.columns)
    for c in cols:
        if c == "paper" and cols.index(c) > 0:
            ours = cols[cols.index(c) - 1]
            name = "Δ"
        elif str(c).endswith(" paper") and str(c)[: -len(" paper")] in cols:
            ours, name = str(c)[: -len(" paper")], f"{str(c)[: -len(' paper')]} Δ"
        else:
            continue
        diff = [num(a) - num(b) for a, b in zip(df[ours], df[c])]
        out.insert(list(out.columns).index(c) + 1, name, [d if math.isfinite(d) else "" for d in diff])
    out.attrs = dict(df.attrs)
    return out


def _has_paper(df: pd.DataFrame) -> bool:
    return any(c == "paper" or str(c).endswith(" paper") for c in df.columns)


def _copy_figure(stem: Path, dest: Path, prefix: str, svg_folder: Path | None = None) -> dict[str, Path]:
    """The PNG and SVG of the figure ``stem`` (a path without suffix) copied into ``dest`` as
    ``PREFIX__NAME.{png,svg}`` (an experiment's SVG lies in ``svg_folder``)."""
    files = {}
    for fmt in ("png", "svg"):
        src = (
            svg_folder / f"{stem.name}.svg" if fmt == "svg" and svg_folder is not None else stem.with_suffix(f".{fmt}")
        )
        if src.is_file():
            files[fmt] = dest / f"{prefix}__{stem.name}.{fmt}"
            shutil.copyfile(src, files[fmt])
    return files


#: Figures of a run or an experiment that head a seed's report (at most one of each item, then these).
HEADLINE = ("tracking", "path_3d", "gamma_tradeoff", "tradeoff")
MAX_HEADLINE = 4


def _write_seed_report(seed: str, quick: bool, done: list[tuple[Item, dict, float]], folder: Path) -> dict:
    """The seed's report.html, tables/ and figures/; returns its summary for the index."""
    from ..report.html import details_html, document, section_html
    from ..report.tables import slug, write_table

    s = SEEDS[seed]
    (folder / "tables").mkdir(parents=True, exist_ok=True)
    (folder / "figures").mkdir(parents=True, exist_ok=True)
    paper: dict[tuple[str, str], pd.DataFrame] = {}  # (item, title) -> table
    other: dict[tuple[str, str], pd.DataFrame] = {}
    headline: dict = {}
    figures: dict = {}
    for item, out, _ in done:
        for title, df in out["tables"].items():
            if _has_paper(df):
                paper[item.name, title] = with_differences(df)
            else:
                other[item.name, title] = df
        ranked = sorted(out["figures"], key=lambda n: n not in HEADLINE)
        for i, fname in enumerate(ranked):
            files = _copy_figure(out["figures"][fname], folder / "figures", slug(item.name), out.get("svg_folder"))
            if not files:
                continue
            entry = (files, f"{item.name}: {out['captions'].get(fname, fname)}")
            head = i == 0 and len(headline) < MAX_HEADLINE
            (headline if head else figures)[f"{item.name} / {fname}"] = entry
    written = []
    for (item_name, title), df in {**paper, **other}.items():
        written += write_table(
            df, f"{title} — {item_name}", folder / "tables", f"{slug(item_name)}__{slug(title)[:60]}"
        )
    runs = pd.DataFrame(
        [
            dict(
                item=item.name,
                kind=item.kind,
                seconds=round(wall, 1),
                status="FAILED: " + "; ".join(out["failed"]) if out["failed"] else "completed",
                note=item.note,
                folder=f"{slug(item.name)}/",
            )
            for item, out, wall in done
        ]
    )
    mode = "quick (shortened runs, fewer draws)" if quick else "full"
    wall = sum(w for *_, w in done)
    parts = [
        f"<h1>{html.escape(s.title)}</h1>",
        f"<p>{html.escape(mode)} · {len(done)} item(s) · {wall:.0f} s · equations mapped to the code: "
        f"<code>{html.escape(s.doc)}</code> · the assumptions that move each number: "
        f"<code>{html.escape(s.assumptions)}</code></p>",
    ]
    if quick:
        parts.append(
            "<p class='bad'>Quick mode: the runs are shortened and use fewer noise seeds and draws, so the "
            "numbers below are not the paper's conditions; run without --quick for them.</p>"
        )
    failed = [f"{item.name}: {f}" for item, out, _ in done for f in out["failed"]]
    if failed:
        parts.append(
            "<div class='bad'><p>FAILED runs:</p><ul>"
            + "".join(f"<li>{html.escape(f)}</li>" for f in failed)
            + "</ul></div>"
        )
    titled = lambda tables: {f"{title} — {name}": df for (name, title), df in tables.items()}  # noqa: E731
    parts += [
        section_html(titled(paper), headline, figures_heading="Headline figures"),
        "<h2>Not reproduced</h2><ul>" + "".join(f"<li>{html.escape(t)}</li>" for t in s.not_reproduced) + "</ul>",
        details_html("What was run (each item's own results folder)", section_html({"Runs": runs}, {})),
        details_html("Every other table and figure", section_html(titled(other), figures, figures_heading=None)),
    ]
    (folder / "report.html").write_text(document(s.title, parts), encoding="utf-8")
    return dict(
        seed=seed,
        title=s.title,
        items=len(done),
        seconds=round(wall, 1),
        paper_tables=len(paper),
        figures=len(headline) + len(figures),
        failed=len(failed),
        tables=[str(p.relative_to(folder)) for p in written],
    )


def _write_index(out: Path, summaries: list[dict], quick: bool, wall: float) -> None:
    from .. import __version__
    from ..report.html import document, section_html
    from ..report.tables import to_markdown

    df = pd.DataFrame(
        [
            {k: s[k] for k in ("seed", "title", "items", "paper_tables", "figures", "failed", "seconds")}
            for s in summaries
        ]
    )
    items = "".join(
        f"<li><a href='{s['seed']}/report.html'>{html.escape(s['title'])}</a>. Not reproduced: "
        + " ".join(html.escape(t) for t in SEEDS[s["seed"]].not_reproduced)
        + "</li>"
        for s in summaries
    )
    title = "fuzzyflight: the seed papers reproduced"
    parts = [
        f"<h1>{title}</h1>",
        f"<p>fuzzyflight <code>{__version__}</code> · {'quick' if quick else 'full'} · {wall:.0f} s in all</p>",
        f"<ul>{items}</ul>",
        section_html({"Seeds": df}, {}),
    ]
    (out / "index.html").write_text(document(title, parts), encoding="utf-8")
    links = "\n".join(f"- [{s['title']}]({s['seed']}/report.html)" for s in summaries)
    (out / "index.md").write_text(f"# {title}\n\n{to_markdown(df)}\n{links}\n", encoding="utf-8")


def _previous_files(out: Path) -> list[str]:
    """The files a previous ``reproduce`` into ``out`` wrote (its manifest lists them)."""
    try:
        m = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    files = m.get("files", []) if isinstance(m, dict) and m.get("kind") == "reproduce" else []
    return [f for f in files if isinstance(f, str) and not Path(f).is_absolute() and ".." not in Path(f).parts]


def reproduce(
    seeds: Sequence[str] | str = "all",
    out: str | Path = "results/reproduce",
    *,
    quick: bool = False,
    progress: bool = False,
) -> Path:
    """Run every item of ``seeds`` (``"all"``, a seed name or a list) into ``out``; returns it.

    Each seed's report (``OUT/SEED/report.html``) puts the paper's tables first (ours, the
    paper's, the difference), then the headline figures, then what is not reproduced, with every
    other table, figure and the list of runs folded below. ``OUT/index.html`` lists the seeds.
    """
    from ..core.progress import progress_bar
    from ..experiments import check_output_folder

    names = list(SEEDS) if seeds == "all" else [seeds] if isinstance(seeds, str) else list(seeds)
    plans = {s: seed_plan(s, quick) for s in names}  # unknown seeds fail before anything runs
    out = check_output_folder(out)
    for p in _previous_files(out):  # the files of a previous reproduce here, and only those
        (out / p).unlink(missing_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    summaries = []
    total = sum(len(p) for p in plans.values())
    from ..report.tables import slug

    n_done, left = 0, ""
    with progress_bar(total, "reproducing", enabled=progress) as bar:
        for seed, plan in plans.items():
            done = []
            for item in plan:
                bar.update(status=f"{seed} {item.name}{left}")
                t = time.perf_counter()
                result = item.run(out / seed / slug(item.name))
                done.append((item, result, time.perf_counter() - t))
                n_done += 1
                rate = (time.perf_counter() - t0) / n_done  # the estimate: the mean time of an item so far
                left = f" · ≈ {rate * (total - n_done):.0f} s left"
                bar.advance(f"{seed} {item.name}{left}")
            summaries.append(_write_seed_report(seed, quick, done, out / seed))
    wall = time.perf_counter() - t0
    _write_index(out, summaries, quick, wall)
    files = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file() and p.name != "manifest.json")
    (out / "manifest.json").write_text(
        json.dumps(
            {
                "kind": "reproduce",
                "seeds": names,
                "quick": quick,
                "command": ["fuzzyflight", *sys.argv[1:]],
                "wall_s": round(wall, 1),
                "summaries": summaries,
                "files": files,
            },
            indent=1,
            default=str,
        )
    )
    return out


def cmd_reproduce(args) -> int:
    """``fuzzyflight reproduce``: run, then print where the reports are."""
    from ..cli import console

    out = reproduce(args.seed, args.out or "results/reproduce", quick=args.quick, progress=sys.stderr.isatty())
    console().print(f"reports written to {out}/ (index.html, SEED/report.html)", markup=False, highlight=False)
    return 0

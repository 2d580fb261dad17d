"""Reproduction of the seed paper's Table 3: LAHC tuning of ``smc``, ``flc``, ``aflc``, ``afflc``
on the on-path payload scenario under one budget and one cost that excludes the start-up
transient, reported next to the paper's values.

The paper's columns are RMS error [m], execution time [s] and convergence iterations. Ours:

* ``rms_tuned``: 3-D position RMS error (t ≥ 5 s) of the best gains (the cost's zero-weight
  ``rmse`` term, from the same simulation that scored them);
* ``wall_time_s``: wall time of the whole tuning run on this machine (the paper does not say
  what its execution time measures);
* ``iters_to_95``: LAHC iterations until the best cost first reached 95 % of its final
  improvement.

Registered as the experiment ``table3`` of the quadrotor plugin (``fuzzyflight experiment run
table3``; ``fuzzyflight tune --table3`` is its alias): :func:`experiment`.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path
from typing import Any

import pandas as pd

from fuzzyflight.tuning import CostSpec, CostTerm, TuneResult, tune

#: Table 3 of seed 000 (RMS error [m], execution time [s], convergence iterations).
PAPER = {
    "smc": dict(rms=0.042, time=4.8, iters=210, iters_text="210"),
    "aflc": dict(rms=0.049, time=3.9, iters=175, iters_text="175"),
    "flc": dict(rms=0.071, time=6.2, iters=250, iters_text="> 250"),
    "afflc": dict(rms=0.023, time=2.3, iters=90, iters_text="≈ 90"),
}

_POS = ("state.x", "state.y", "state.z")
_ROTORS_CMD = tuple(f"cmd.Omega{i}" for i in range(1, 5))
_ROTORS = tuple(f"input.Omega{i}" for i in range(1, 5))


#: Start of every cost window [s]: the start-up transient is excluded from the cost.
T_COST = 5.0
#: The ripple term's options: the same as the scenarios' ``rotor_ripple`` metric entry.
RIPPLE = dict(t_start=10.0, window=3.0, cutoff_window=0.5)


def table3_cost() -> CostSpec:
    """The cost used for Table 3 and the shipped tuned gains (see ``docs/assumptions.md``): ISE of the
    3-D position error for t ≥ 5 s + 0.01·rotor saturation time + 1e-4·Σ rotor ripple
    (``rotor_ripple``, the scenarios' definition); the RMS error (t ≥ 5 s) is a zero-weight term
    (reported, not optimised)."""
    return CostSpec(
        terms=(
            CostTerm("ise", _POS, weight=1.0, t_start=T_COST),
            CostTerm("saturation_time", _ROTORS_CMD, weight=0.01, t_start=T_COST),
            CostTerm("rotor_ripple", _ROTORS, weight=1e-4, **RIPPLE),
            CostTerm("rmse", _POS, weight=0.0, t_start=T_COST),
        ),
        divergence_penalty=1.0e3,
    )


def _rms(res: TuneResult, row: int) -> float:
    return float(res.history[f"term.{CostTerm('rmse', _POS).label}"].iloc[row])


#: The scenario and controllers of ``fuzzyflight tune --table3`` without arguments.
DEFAULT_SCENARIO = "quadrotor-payload-onpath"
DEFAULT_CONTROLLERS = ("smc", "flc", "aflc", "afflc")


def table3(
    scenario: str = DEFAULT_SCENARIO,
    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS,
    *,
    budget: int = 200,
    chains: int = 1,
    history_length: int = 20,
    seed: int = 0,
    cost: Any = None,
    progress: bool = False,
    out: str | Path | None = None,
) -> tuple[pd.DataFrame, dict[str, TuneResult]]:
    """Tune each controller with LAHC (same budget, cost, seed) and tabulate ours vs the paper.

    Returns the table and the :class:`TuneResult` of each controller; with ``out``, writes
    ``table3.csv``, ``table3.md``, a self-contained ``report.html`` (table and convergence plots),
    ``tuned_gains.toml`` (:func:`write_tuned_gains`) and one tuning folder per controller.
    """
    spec = cost if cost is not None else table3_cost()
    rows, results = [], {}
    for name in controllers:
        res = tune(
            name,
            scenario,
            method="lahc",
            budget=budget,
            chains=chains,
            history_length=history_length,
            seed=seed,
            cost=spec,
            progress=progress,
            out=None if out is None else Path(out) / name,
        )
        results[name] = res
        best_row = int(res.history["cost"].idxmin())
        paper = PAPER.get(name, {})
        rows.append(
            dict(
                controller=name,
                rms_start_m=_rms(res, 0) if _has_rms(res) else float("nan"),
                rms_tuned_m=_rms(res, best_row) if _has_rms(res) else float("nan"),
                rms_paper_m=paper.get("rms", float("nan")),
                wall_time_s=res.wall_time,
                time_paper_s=paper.get("time", float("nan")),
                iters_to_95=res.rounds_to(0.95),
                iters_paper=paper.get("iters_text", ""),
                cost_start=res.initial_cost,
                cost_best=res.best_cost,
                evaluations=res.n_evaluations,
                diverged=int(res.history["diverged"].sum()),
            )
        )
    table = pd.DataFrame(rows)
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        table.to_csv(out / "table3.csv", index=False)
        (out / "table3.md").write_text(to_markdown(table, budget=budget, chains=chains, L=history_length, seed=seed))
        write_tuned_gains(out, str(scenario))
        from fuzzyflight.report import html_page

        intro = [
            f"<p>LAHC on <code>{scenario}</code>: budget {budget}, chains {chains}, L = {history_length}, "
            f"seed {seed}; the same cost for every controller. Paper values from seed 000, Table 3.</p>"
        ]
        figs = {
            f"{n}: convergence": out / n / "convergence.png" for n in results if (out / n / "convergence.png").is_file()
        }
        page = html_page("fuzzyflight — Table 3 (LAHC tuning), ours vs the paper", intro, {"Table 3": table}, figs)
        (out / "report.html").write_text(page, encoding="utf-8")
    return table, results


def experiment(
    *,
    scenario: str = DEFAULT_SCENARIO,
    controllers: list[str] | None = None,
    budget: int = 200,
    chains: int = 1,
    history_length: int = 20,
    seed: int = 0,
    cost: str = "",
    quiet: bool = False,
):
    """Table 3 as an experiment report: the table (ours vs the paper), and as files the tuned gains
    (``tuned_gains.toml``) and one tuning folder per controller (``best_gains.toml``,
    ``history.parquet``, ``summary.json``, ``convergence.png``). ``controllers`` default: ``smc``,
    ``flc``, ``aflc``, ``afflc``; ``cost``: a cost file (default :func:`table3_cost`); ``quiet``: no
    progress bar (shown on a terminal otherwise)."""
    from fuzzyflight.core import registry
    from fuzzyflight.core.errors import ConfigError
    from fuzzyflight.experiments import ExperimentReport
    from fuzzyflight.scenarios import load

    names = tuple(controllers) if controllers else DEFAULT_CONTROLLERS
    for key, v, least in (("budget", budget, 1), ("chains", chains, 1), ("history_length", history_length, 1)):
        if isinstance(v, bool) or not isinstance(v, int) or v < least:
            raise ConfigError(f"{key} must be an integer >= {least}, got {v!r}")
    if budget < chains:
        raise ConfigError(f"budget ({budget}) must be at least chains ({chains}): each round evaluates one per chain")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed must be an integer >= 0, got {seed!r}")
    load(scenario)  # an unknown scenario or controller fails before anything is tuned
    for n in names:
        registry.controller(n)
    with tempfile.TemporaryDirectory() as tmp:
        table, _ = table3(
            scenario,
            names,
            budget=budget,
            chains=chains,
            history_length=history_length,
            seed=seed,
            cost=cost or None,
            progress=not quiet and sys.stderr.isatty(),
            out=tmp,
        )
        own = {"report.html", "table3.csv", "table3.md"}  # the experiment writes its own report and table
        files = {
            p.relative_to(tmp).as_posix(): p.read_bytes()
            for p in sorted(Path(tmp).rglob("*"))
            if p.is_file() and p.relative_to(tmp).as_posix() not in own
        }
    return ExperimentReport(
        title="Table 3 of seed 000: LAHC tuning, ours vs the paper",
        description=(
            f"LAHC on {scenario}: budget {budget}, chains {chains}, L = {history_length}, seed {seed}; the same "
            f"cost for every controller ({'from ' + cost if cost else 'table3_cost()'}). Paper values from "
            "seed 000, Table 3. tuned_gains.toml holds the best gains (fuzzyflight run --gains)."
        ),
        tables={"table3": table},
        files=files,
    )


def table3_command(
    scenario: str,
    controllers: tuple[str, ...],
    *,
    budget: int,
    chains: int,
    history_length: int,
    seed: int,
) -> str:
    """The ``fuzzyflight tune --table3`` command line that reproduces these settings (its ``--out``:
    the folder that holds the file)."""
    parts = ["fuzzyflight tune --table3"]
    if tuple(controllers) != DEFAULT_CONTROLLERS:
        parts.append(",".join(controllers))
    if scenario != DEFAULT_SCENARIO:
        parts.append(f"--scenario {scenario}")
    parts.append(f"--budget {budget} --chains {chains} --history {history_length}")
    if seed:
        parts.append(f"--seed {seed}")
    return " ".join(parts)


def _term_text(t: dict) -> str:
    window = (f"t >= {t['t_start']:g} s" if "t_start" in t else "whole run") + (
        f" to {t['t_end']:g} s" if t.get("t_end") is not None else ""
    )
    return f"{t.get('weight', 1.0):g} x {t['kind']}({window})"


def write_tuned_gains(out: str | Path, scenario: str | None = None) -> Path:
    """Write ``OUT/tuned_gains.toml`` from a Table 3 folder (``table3.csv`` and each controller's
    ``summary.json``): the file shipped as the package's tuned gains. Its header holds the exact
    ``fuzzyflight tune --table3`` command (rebuilt from the recorded settings) and the cost; then one
    ``[controller.NAME]`` table of best gains per controller, what ``--gains`` / ``--tuned`` read.
    ``scenario``: as given to the command (a name or a TOML path; default the recorded name)."""
    import json

    import tomli_w

    out = Path(out)
    names = tuple(pd.read_csv(out / "table3.csv").controller)
    summ = {n: json.loads((out / n / "summary.json").read_text()) for n in names}
    st = summ[names[0]]["settings"]
    scenario = scenario if scenario is not None else summ[names[0]]["scenario"]
    cmd = table3_command(
        scenario,
        names,
        budget=st["budget"],
        chains=st["chains"],
        history_length=st["history_length"],
        seed=st["seed"],
    )
    lines = [
        "# LAHC-tuned gains of seed 000 (Table 3 on equal terms; see docs/tuning.md), written by",
        f"#   {cmd}",
        f"# on {scenario}; the same budget, seed and cost for every controller; the cost (table3_cost()",
        "# unless --cost was given; weight x term over its window, signals in summary.json):",
        "#   " + " + ".join(_term_text(t) for t in summ[names[0]]["cost"]["terms"]),
        "# Use with: fuzzyflight run quadrotor-payload-onpath --tuned (or --gains THIS_FILE).",
        "",
    ]
    for n, sm in summ.items():
        lines.append(
            f"# {n}: cost {sm['initial_cost']:.4g} -> {sm['best_cost']:.4g} in {sm['evaluations']} evaluations"
        )
        lines += [tomli_w.dumps({"controller": {n: sm["best_gains"]}}).strip(), ""]
    path = out / "tuned_gains.toml"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def _has_rms(res: TuneResult) -> bool:
    return f"term.{CostTerm('rmse', _POS).label}" in res.history


def to_markdown(table: pd.DataFrame, **settings: Any) -> str:
    """Table 3 as Markdown, ours next to the paper's values."""
    head = (
        "| controller | RMS start (m) | RMS tuned (m) | paper RMS (m) | tuning wall time (s) | paper time (s) "
        "| iterations to 95 % | paper iterations | cost start | cost best | diverged candidates |"
    )
    lines = [f"LAHC settings: {', '.join(f'{k}={v}' for k, v in settings.items())}", "", head, "|" + "---|" * 11]
    for r in table.itertuples():
        lines.append(
            f"| {r.controller} | {r.rms_start_m:.4f} | {r.rms_tuned_m:.4f} | {r.rms_paper_m:.3f} | "
            f"{r.wall_time_s:.1f} | {r.time_paper_s:.1f} | {r.iters_to_95} | {r.iters_paper} | "
            f"{r.cost_start:.4g} | {r.cost_best:.4g} | {r.diverged} |"
        )
    return "\n".join(lines) + "\n"

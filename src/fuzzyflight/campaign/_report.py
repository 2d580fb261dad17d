"""Campaign report: summary statistics per controller, box plots, an effort–accuracy scatter,
heatmaps for two-parameter grids, and a self-contained HTML page.

Statistics of a metric are taken over the *completed* runs of a (scenario, controller) pair;
the number of failed runs (diverged, out of bounds, error) is reported next to them, since a
controller that diverges often must not look good because its failures carry no metric.

Worst-case CVaR (all metrics are "lower is better"): at level α,

    CVaR_α(X) = VaR_α + E[(X − VaR_α)⁺] / (1 − α),   VaR_α = the α-quantile of X

(Rockafellar & Uryasev, "Optimization of conditional value-at-risk", J. Risk 2(3), 2000, eq. 9,
applied to the empirical distribution of the runs: the mean of the worst (1 − α) share of the
runs, the boundary run weighted fractionally).
"""

from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import ConfigError
from ._store import Store

__all__ = ["cvar", "summary", "write_report"]


def cvar(values: np.ndarray, level: float = 0.95) -> float:
    """Upper-tail conditional value-at-risk of ``values`` at ``level`` (see the module docstring)."""
    x = np.sort(np.asarray(values, dtype=float))
    x = x[np.isfinite(x)]
    n = len(x)
    if n == 0:
        return math.nan
    k = int(math.ceil(level * n - 1e-12))  # VaR = x[k-1]: the smallest x with F(x) >= level
    var = x[max(k - 1, 0)]
    return float(var + np.sum(np.maximum(x - var, 0.0)) / ((1.0 - level) * n))


def summary(df: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    """One row per (scenario, controller, metric): runs, failed, mean, std, min, p5, p50, p95, max, CVaR."""
    metrics = [c for c in df.columns if c.startswith("metric.")]
    rows = []
    for (sc, ctrl), part in df.groupby(["scenario", "controller"], sort=False):
        ok = part["status"] == "completed"
        for m in metrics:
            v = part.loc[ok, m].to_numpy(dtype=float)
            v = v[~np.isnan(v)]
            q = np.percentile(v, [5, 50, 95]) if len(v) else [math.nan] * 3
            rows.append(dict(scenario=sc, controller=ctrl, metric=m.removeprefix("metric."), runs=len(part),
                             failed=int((~ok).sum()), mean=float(np.mean(v)) if len(v) else math.nan,
                             std=float(np.std(v, ddof=1)) if len(v) > 1 else math.nan,
                             min=float(np.min(v)) if len(v) else math.nan, p5=q[0], p50=q[1], p95=q[2],
                             max=float(np.max(v)) if len(v) else math.nan,
                             **{f"cvar{round(level * 100):d}": cvar(v, level)}))
    return pd.DataFrame(rows)


def _pick(metrics: list[str], wanted: str | None, fallback: list[str], what: str) -> str | None:
    if wanted is not None:
        if wanted not in metrics:
            raise ConfigError(f"report {what} metric {wanted!r} is not in the results; known: {', '.join(metrics)}",
                              key=f"report.{what}")
        return wanted
    return next((m for m in fallback if m in metrics), None)


def write_report(root: str | Path) -> Path:
    """Write ``report/`` (summary.csv, statuses.csv, figures/*.png, report.html) of a results folder.

    Returns the path of ``report.html``.
    """
    from ..report.html import html_page
    from ..report.style import figure_style

    with figure_style():
        return _write_report(root, html_page)


def _write_report(root, html_page) -> Path:
    import matplotlib.pyplot as plt

    from ..report.style import Colours, fixed_layout, legend_above

    store = Store(root)
    meta = store.meta()
    df = store.load()
    if df.empty or "status" not in df:
        raise ConfigError("the campaign has no stored runs yet", source=str(store.root))
    rep = meta["spec"].get("report", {})
    level = float(rep.get("cvar_level", 0.95))
    units = store.units()
    out = store.root / "report"
    figs = out / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    summ = summary(df, level)
    summ.insert(3, "unit", [units.get(m, "") for m in summ["metric"]])
    summ.to_csv(out / "summary.csv", index=False)
    statuses = df.groupby(["scenario", "controller", "status"], sort=False).size().rename("runs").reset_index()
    statuses.to_csv(out / "statuses.csv", index=False)
    metrics = [c.removeprefix("metric.") for c in df.columns if c.startswith("metric.")]
    files: dict[str, Path] = {}
    ok = df[df["status"] == "completed"]
    colours = Colours(list(dict.fromkeys(df["controller"])))  # one colour per controller, as in run reports
    for sc, part in ok.groupby("scenario", sort=False):
        ctrls = list(dict.fromkeys(df.loc[df.scenario == sc, "controller"]))
        for m in metrics:
            data = [part.loc[part.controller == c, f"metric.{m}"].dropna().to_numpy() for c in ctrls]
            if not any(len(d) for d in data):
                continue
            fig, ax = plt.subplots(figsize=(1.4 + 1.1 * len(ctrls), 3.2))
            box = ax.boxplot([d if len(d) else [np.nan] for d in data], tick_labels=ctrls, patch_artist=True,
                             medianprops={"color": "black"})
            for patch, c in zip(box["boxes"], ctrls):
                patch.set(facecolor=colours(c), alpha=0.75)
            ax.set_ylabel(f"{m} [{units.get(m, '')}]")
            ax.set_title(f"{sc}: {m}")
            fixed_layout(fig)
            f = figs / f"box-{sc}-{m}.png"
            _save(fig, f)
            files[f"{sc}: {m} per controller (completed runs)"] = f
        acc = _pick(metrics, rep.get("accuracy"), metrics[:1], "accuracy")
        eff = _pick(metrics, rep.get("effort"), [m for m in metrics if "energy" in m or "effort" in m], "effort")
        if acc and eff and acc != eff:
            fig, ax = plt.subplots(figsize=(5.5, 4))
            for c in ctrls:
                p = part[part.controller == c]
                ax.scatter(p[f"metric.{eff}"], p[f"metric.{acc}"], s=10, alpha=0.6, color=colours(c), label=c)
            ax.set_xlabel(f"{eff} [{units.get(eff, '')}]")
            ax.set_ylabel(f"{acc} [{units.get(acc, '')}]")
            fixed_layout(fig, legend=True, top=0.8)
            ax.set_title(f"{sc}: effort–accuracy, one point per run")
            legend_above(fig, [ax])
            f = figs / f"scatter-{sc}.png"
            _save(fig, f)
            files[f"{sc}: effort ({eff}) against accuracy ({acc})"] = f
        grid = meta.get("grid", [])
        if len(grid) == 2 and acc:
            a, b = (f"param.{g}" for g in grid)
            fig, axes = plt.subplots(1, len(ctrls), figsize=(3.6 * len(ctrls), 3.2), squeeze=False)
            for ax, c in zip(axes[0], ctrls):
                p = part[part.controller == c]
                piv = p.pivot_table(index=b, columns=a, values=f"metric.{acc}", aggfunc="mean")
                if piv.empty:
                    ax.set_axis_off()
                    continue
                im = ax.imshow(piv.to_numpy(), origin="lower", aspect="auto", cmap="viridis")
                ax.set_xticks(range(len(piv.columns)), [f"{v:.3g}" for v in piv.columns], fontsize=7)
                ax.set_yticks(range(len(piv.index)), [f"{v:.3g}" for v in piv.index], fontsize=7)
                ax.set_xlabel(grid[0], fontsize=8)
                ax.set_ylabel(grid[1], fontsize=8)
                ax.set_title(f"{c}: mean {acc}")
                fig.colorbar(im, ax=ax)
            fixed_layout(fig, top=0.35, wspace=0.5)
            f = figs / f"heatmap-{sc}.png"
            _save(fig, f)
            files[f"{sc}: mean {acc} over the {grid[0]} × {grid[1]} grid"] = f
    spec = meta["spec"]
    intro = [f"<p>{html.escape(spec.get('description', ''))}</p>",
             f"<p>{len(df)} of {meta['n_runs']} runs stored · seed <code>{spec['seed']}</code> · sampler "
             f"<code>{spec['sampler']}</code> · {spec['runs']} replicates per scenario × controller × grid point · "
             f"digest <code>{meta['digest'][:16]}</code></p>",
             "<p>Statistics over the completed runs; <em>failed</em> counts the others. "
             f"CVaR{round(level * 100)}: mean of the worst {100 * (1 - level):.3g} % of the runs.</p>"]
    params = [c for c in df.columns if c.startswith("param.")]
    tables = {"Summary": summ, "Run status": statuses}
    if params:
        tables["Sampled parameters"] = df[params].describe().T.reset_index().rename(columns={"index": "path"})
    page = out / "report.html"
    page.write_text(html_page(f"fuzzyflight campaign — {meta['name']}", intro, tables, files), encoding="utf-8")
    return page


def _save(fig, path) -> None:
    """Write a report figure (PNG, 200 dpi, the run reports' default) and free it."""
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=200)
    plt.close(fig)

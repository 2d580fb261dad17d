"""Campaign report: summary statistics per controller, box plots, an effort–accuracy scatter,
heatmaps for two-parameter grids, and a self-contained HTML page.

Statistics of a metric are taken over the *completed* runs of a (scenario, controller) pair;
the number of failed runs (diverged, out of bounds, error) is reported next to them, since a
controller that diverges often must not look good because its failures carry no metric. A
completed run whose metric is NaN (not defined for that run) is left out of the statistics and
counted as ``undefined``. Infinite values (a settling time of ∞: the signal never settled) are
values like any other: they count in every statistic (see :func:`describe`).

Worst-case CVaR (all metrics are "lower is better"): at level α, over ``n`` sorted values
``x_(1) ≤ … ≤ x_(n)``,

    CVaR_α(X) = VaR_α + E[(X − VaR_α)⁺] / (1 − α),   VaR_α = x_(k), k = ⌈α n⌉

(Rockafellar & Uryasev, "Optimization of conditional value-at-risk", J. Risk 2(3), 2000, eq. 9,
applied to the empirical distribution of the runs), computed as the weighted mean of the worst
(1 − α) share of the runs that it equals, the boundary run weighted fractionally:

    CVaR_α = [(k − α n) x_(k) + Σ_{i > k} x_(i)] / ((1 − α) n)

so that an infinite value in the tail gives an infinite CVaR instead of ∞ − ∞.
"""

from __future__ import annotations

import html
import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..core.errors import ConfigError
from ._store import Store

__all__ = ["cvar", "describe", "quantile", "summary", "write_report"]


def _weighted_sum(w: np.ndarray, x: np.ndarray) -> float:
    """``Σ w_i x_i`` over ``w_i > 0`` (weights summing to 1): ±∞ when the values with weight
    include ±∞ of one sign only, NaN when they include both (∞ − ∞), no warning either way."""
    x = x[w > 0]
    w = w[w > 0]
    pos, neg = bool(np.any(x == math.inf)), bool(np.any(x == -math.inf))
    if pos or neg:
        return math.nan if pos and neg else (math.inf if pos else -math.inf)
    return float(np.sum(w * x))


def _defined(values: np.ndarray) -> np.ndarray:
    """The sorted values without NaN (±∞ kept)."""
    x = np.asarray(values, dtype=float).ravel()
    return np.sort(x[~np.isnan(x)])


def quantile(values: np.ndarray, p: float) -> float:
    """The ``p``-quantile (``0 ≤ p ≤ 1``) of ``values`` without NaN, by linear interpolation
    between the order statistics (Hyndman & Fan 1996, definition 7, numpy's default):
    ``h = (n − 1) p``, ``Q = (1 − w) x_(⌊h⌋+1) + w x_(⌊h⌋+2)``, ``w = h − ⌊h⌋``. A weight of 0
    or two equal neighbours give that order statistic itself (∞ between two ∞), an infinite
    neighbour with positive weight gives ∞; NaN when there is no value."""
    x = _defined(values)
    n = len(x)
    if n == 0:
        return math.nan
    h = (n - 1) * float(p)
    lo = min(int(math.floor(h)), n - 1)
    hi = min(lo + 1, n - 1)
    w = h - lo
    a, b = x[lo], x[hi]
    if w == 0 or a == b:
        return float(a)
    if math.isfinite(a) and math.isfinite(b):
        return float(a + w * (b - a))
    return _weighted_sum(np.array([1.0 - w, w]), np.array([a, b]))


def cvar(values: np.ndarray, level: float = 0.95) -> float:
    """Upper-tail conditional value-at-risk of ``values`` at ``level`` (see the module docstring):
    NaN values are left out, an infinite value in the worst (1 − α) share makes it infinite; NaN
    when there is no value."""
    if not 0 < level < 1:
        raise ConfigError(f"the CVaR level must lie in (0, 1), got {level!r}")
    x = _defined(values)
    n = len(x)
    if n == 0:
        return math.nan
    k = max(int(math.ceil(level * n - 1e-12)), 1)  # VaR = x_(k): the smallest x with F(x) >= level
    w = np.zeros(n)
    w[k - 1] = max(k - level * n, 0.0) / ((1.0 - level) * n)
    w[k:] = 1.0 / ((1.0 - level) * n)
    return _weighted_sum(w / w.sum(), x)


def describe(values: np.ndarray, level: float = 0.95) -> dict[str, float]:
    """``n, infinite, mean, std, min, p5, p50, p95, max, cvar<level>`` of ``values`` (NaN left out).

    With infinite values: ``mean`` is ±∞ (NaN when both signs occur: ∞ − ∞); ``std`` (``ddof =
    1``) is ∞ unless every value is the same; ``min``, ``max`` and the percentiles are order
    statistics (:func:`quantile`); ``cvar`` as :func:`cvar`. Every statistic is NaN without a
    value, ``std`` also with one."""
    x = _defined(values)
    n = len(x)
    inf = int(np.sum(np.isinf(x)))
    out = dict(n=n, infinite=inf)
    if n == 0:
        mean = std = lo = hi = math.nan
    else:
        mean = _weighted_sum(np.full(n, 1.0 / n), x) if inf else float(np.mean(x))
        lo, hi = float(x[0]), float(x[-1])
        if n < 2:
            std = math.nan
        elif inf:
            std = 0.0 if lo == hi else math.inf
        else:
            std = float(np.std(x, ddof=1))
    out.update(
        mean=mean,
        std=std,
        min=lo,
        p5=quantile(x, 0.05),
        p50=quantile(x, 0.5),
        p95=quantile(x, 0.95),
        max=hi,
        **{f"cvar{round(level * 100):d}": cvar(x, level)},
    )
    return out


def summary(df: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    """One row per (scenario, controller, metric): ``runs``, ``failed`` (runs not completed),
    ``undefined`` (completed runs whose metric is NaN), then :func:`describe` of the completed
    runs' values (``n`` of them, ``infinite`` of those ±∞)."""
    metrics = [c for c in df.columns if c.startswith("metric.")]
    rows = []
    for (sc, ctrl), part in df.groupby(["scenario", "controller"], sort=False):
        ok = part["status"] == "completed"
        for m in metrics:
            v = part.loc[ok, m].to_numpy(dtype=float)
            rows.append(
                dict(
                    scenario=sc,
                    controller=ctrl,
                    metric=m.removeprefix("metric."),
                    runs=len(part),
                    failed=int((~ok).sum()),
                    undefined=int(np.isnan(v).sum()),
                    **describe(v, level),
                )
            )
    return pd.DataFrame(rows)


def _pick(metrics: list[str], wanted: str | None, fallback: list[str], what: str) -> str | None:
    if wanted is not None:
        if wanted not in metrics:
            raise ConfigError(
                f"report {what} metric {wanted!r} is not in the results; known: {', '.join(metrics)}",
                key=f"report.{what}",
            )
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

    from ..report.style import Colours, legend_above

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
    skipped: list[str] = []
    colours = Colours(list(dict.fromkeys(df["controller"])))  # one colour per controller, as in run reports
    for sc, rows in df.groupby("scenario", sort=False):
        ctrls = list(dict.fromkeys(rows["controller"]))
        part = rows[rows["status"] == "completed"]
        for m in metrics:
            col = f"metric.{m}"
            data = [part.loc[part.controller == c, col].to_numpy(dtype=float) for c in ctrls]
            data = [d[np.isfinite(d)] for d in data]
            note = _left_out(rows, ctrls, [col])
            if not any(len(d) for d in data):
                skipped.append(f"{sc}: no box plot of {m}, no completed run has a finite value ({note})")
                continue
            fig, ax = plt.subplots(figsize=(1.4 + 1.1 * len(ctrls), 3.2))
            box = ax.boxplot(data, tick_labels=ctrls, patch_artist=True, medianprops={"color": "black"})
            for patch, c in zip(box["boxes"], ctrls):
                patch.set(facecolor=colours(c), alpha=0.75)
            for i, d in enumerate(data):
                if not len(d):
                    ax.text(
                        i + 1,
                        0.5,
                        "no finite\nvalue",
                        transform=ax.get_xaxis_transform(),
                        ha="center",
                        va="center",
                        fontsize=7,
                    )
            ax.set_ylabel(f"{m} [{units.get(m, '')}]")
            ax.set_title(f"{sc}: {m}")
            _note(fig, note)
            f = figs / f"box-{sc}-{m}.png"
            _save(fig, f)
            files[_caption(f"{sc}: {m} per controller (completed runs, finite values)", note)] = f
        acc = _pick(metrics, rep.get("accuracy"), metrics[:1], "accuracy")
        eff = _pick(metrics, rep.get("effort"), [m for m in metrics if "energy" in m or "effort" in m], "effort")
        if acc and eff and acc != eff:
            cols = [f"metric.{eff}", f"metric.{acc}"]
            note = _left_out(rows, ctrls, cols)
            fig, ax = plt.subplots(figsize=(5.5, 4))
            for c in ctrls:
                p = part[part.controller == c]
                p = p[np.isfinite(p[cols].to_numpy(dtype=float)).all(axis=1)]
                ax.scatter(p[cols[0]], p[cols[1]], s=10, alpha=0.6, color=colours(c), label=c)
            ax.set_xlabel(f"{eff} [{units.get(eff, '')}]")
            ax.set_ylabel(f"{acc} [{units.get(acc, '')}]")
            ax.set_title(f"{sc}: effort–accuracy, one point per run")
            legend_above(fig, [ax])
            _note(fig, note, legend=True, top=0.8)
            f = figs / f"scatter-{sc}.png"
            _save(fig, f)
            files[_caption(f"{sc}: effort ({eff}) against accuracy ({acc})", note)] = f
        grid = meta.get("grid", [])
        if len(grid) == 2 and acc:
            a, b = (f"param.{g}" for g in grid)
            col = f"metric.{acc}"
            note = _left_out(rows, ctrls, [col])
            note = "; ".join(x for x in (note, "blank cells: no value, or a mean that is not finite") if x)
            fig, axes = plt.subplots(1, len(ctrls), figsize=(3.6 * len(ctrls), 3.2), squeeze=False)
            for ax, c in zip(axes[0], ctrls):
                p = part[part.controller == c]
                piv = p.pivot_table(
                    index=b,
                    columns=a,
                    values=col,
                    dropna=False,
                    aggfunc=lambda v: describe(v.to_numpy(dtype=float))["mean"],
                )
                if piv.empty:
                    ax.set_axis_off()
                    continue
                z = piv.to_numpy(dtype=float)
                im = ax.imshow(np.ma.masked_invalid(z), origin="lower", aspect="auto", cmap="viridis")
                ax.set_xticks(range(len(piv.columns)), [f"{v:.3g}" for v in piv.columns], fontsize=7)
                ax.set_yticks(range(len(piv.index)), [f"{v:.3g}" for v in piv.index], fontsize=7)
                ax.set_xlabel(grid[0], fontsize=8)
                ax.set_ylabel(grid[1], fontsize=8)
                ax.set_title(f"{c}: mean {acc}")
                if np.isfinite(z).any():
                    fig.colorbar(im, ax=ax)
            _note(fig, note, top=0.35, wspace=0.5)
            f = figs / f"heatmap-{sc}.png"
            _save(fig, f)
            files[_caption(f"{sc}: mean {acc} over the {grid[0]} × {grid[1]} grid", note)] = f
    spec = meta["spec"]
    intro = [
        f"<p>{html.escape(spec.get('description', ''))}</p>",
        f"<p>{len(df)} of {meta['n_runs']} runs stored · seed <code>{spec['seed']}</code> · sampler "
        f"<code>{spec['sampler']}</code> · {spec['runs']} replicates per scenario × controller × grid point · "
        f"digest <code>{meta['digest'][:16]}</code></p>",
        "<p>Statistics over the completed runs; <em>failed</em> counts the others, <em>undefined</em> "
        "the completed runs whose metric is NaN (left out), <em>infinite</em> the values ±∞ (kept: a "
        "mean, a percentile or a CVaR that reaches one is ∞). "
        f"CVaR{round(level * 100)}: mean of the worst {100 * (1 - level):.3g} % of the runs. The figures "
        "show finite values of completed runs; each says what it leaves out.</p>",
        *(f"<p>{html.escape(x)}</p>" for x in skipped),
    ]
    params = [c for c in df.columns if c.startswith("param.")]
    tables = {"Summary": summ, "Run status": statuses}
    if params:
        tables["Sampled parameters"] = df[params].describe().T.reset_index().rename(columns={"index": "path"})
    page = out / "report.html"
    page.write_text(html_page(f"fuzzyflight campaign — {meta['name']}", intro, tables, files), encoding="utf-8")
    return page


def _left_out(rows: pd.DataFrame, ctrls: list[str], cols: list[str]) -> str:
    """What a figure of the columns ``cols`` leaves out of ``rows``, per controller: failed runs,
    completed runs with an undefined (NaN) or an infinite value (``""``: nothing)."""
    parts = []
    for c in ctrls:
        p = rows[rows.controller == c]
        ok = (p["status"] == "completed").to_numpy()
        v = p.loc[ok, cols].to_numpy(dtype=float)
        nan = np.isnan(v).any(axis=1)
        inf = np.isinf(v).any(axis=1) & ~nan
        items = [
            f"{n} {what}"
            for n, what in (
                (int((~ok).sum()), "failed"),
                (int(nan.sum()), "undefined (NaN)"),
                (int(inf.sum()), "infinite (±∞)"),
            )
            if n
        ]
        if items:
            parts.append(f"{c}: {', '.join(items)} of {len(p)} runs")
    return f"not shown: {'; '.join(parts)}" if parts else ""


def _caption(text: str, note: str) -> str:
    return f"{text}; {note}" if note else text


def _note(fig, note: str, *, top: float | None = None, **kw) -> None:
    """Lay out ``fig`` (:func:`fuzzyflight.report.style.fixed_layout`) with ``note`` written across
    its top; the axes and a figure legend move down to make room for it."""
    import textwrap

    from ..report.style import MARGINS, fixed_layout

    top = top if top is not None else MARGINS["top_legend" if kw.get("legend") else "top"]
    if note:
        w, h = fig.get_size_inches()
        text = textwrap.fill(note, width=max(30, int(w * 15)))
        room = 0.05 + 0.12 * (text.count("\n") + 1)
        fig.text(0.02, 1 - 0.04 / h, text, ha="left", va="top", fontsize=6.5, color="#a33")
        for legend in fig.legends:
            legend.set_bbox_to_anchor((0.5, 1 - room / h), transform=fig.transFigure)
        top += room
    fixed_layout(fig, top=top, **kw)


def _save(fig, path) -> None:
    """Write a report figure (PNG, 200 dpi, the run reports' default) and free it."""
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=200)
    plt.close(fig)

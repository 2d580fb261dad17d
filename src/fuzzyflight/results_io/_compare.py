"""Metrics of several ``run`` results folders side by side, with their differences, and signals of
one folder drawn in the project's figure style (``fuzzyflight compare``, ``fuzzyflight plot``)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ..core.errors import ConfigError, UnknownNameError
from ._folder import RunResults, load_run

__all__ = ["compare", "compare_figure", "folder_labels", "plot_folder"]


def folder_labels(paths: Sequence[Path]) -> list[str]:
    """Short distinct labels of folders: the last path component, or as many of the last ones as
    needed to tell them apart (``a/run`` and ``b/run``)."""
    parts = [Path(p).resolve().parts for p in paths]
    for k in range(1, max(len(p) for p in parts) + 1):
        labels = ["/".join(p[-k:]) for p in parts]
        if len(set(labels)) == len(labels):
            return labels
    raise ConfigError(f"the same folder is given twice: {paths}")


def compare(
    runs: Sequence[RunResults | str | Path],
    labels: Sequence[str] | None = None,
    *,
    metrics: Sequence[str] | None = None,
    controllers: Sequence[str] | None = None,
) -> pd.DataFrame:
    """The metrics of ``runs`` side by side, each against the first.

    Rows are ``(controller, metric, unit)``, in the order of the first folder, then what only the
    others have. Columns: one value column per folder (its label), then for each later folder
    ``Δ LABEL`` (its value minus the first's) and ``Δ% LABEL`` (that difference in per cent of
    the first's magnitude; blank where the first is 0 or not finite). When every folder ran one
    controller and their names differ (two controllers, one folder each), the rows are the
    metrics and ``controller`` reads ``a | b``. A blank cell: the folder has no such row, or its
    run failed (``NaN``).

    Parameters
    ----------
    runs
        Two or more ``run`` results folders: paths or :class:`~fuzzyflight.results_io.RunResults`.
    labels
        Column labels (default: :func:`folder_labels`).
    metrics, controllers
        Only these (each name checked against what the folders hold).
    """
    if len(runs) < 2:
        raise ConfigError("compare needs two or more results folders")
    runs = [r if isinstance(r, RunResults) else load_run(r) for r in runs]
    labels = list(labels) if labels is not None else folder_labels([r.path for r in runs])
    frames = []
    names = [list(dict.fromkeys(r.metrics.controller)) for r in runs]
    single = all(len(n) == 1 for n in names) and len({n[0] for n in names}) > 1
    for r, lab in zip(runs, labels):
        df = r.metrics[["controller", "metric", "unit", "value"]].copy()
        if single:
            df["controller"] = " | ".join(dict.fromkeys(n[0] for n in names))
        df["folder"] = lab
        frames.append(df)
    long = pd.concat(frames, ignore_index=True)
    for what, names in (("metric", metrics), ("controller", controllers)):
        if names is None:
            continue
        known = list(dict.fromkeys(long[what]))
        for n in names:
            if n not in known:
                raise UnknownNameError(what, n, known)
        long = long[long[what].isin(list(names))]
    keys = list(dict.fromkeys(zip(long.controller, long.metric, long.unit)))
    value = {(c, m, u, f): v for c, m, u, f, v in zip(long.controller, long.metric, long.unit, long.folder, long.value)}
    out = pd.DataFrame(keys, columns=["controller", "metric", "unit"])
    for lab in labels:
        out[lab] = [value.get((*k, lab), math.nan) for k in keys]
    base = out[labels[0]].to_numpy(dtype=float)
    for lab in labels[1:]:
        other = out[lab].to_numpy(dtype=float)
        with np.errstate(invalid="ignore", divide="ignore"):
            diff = other - base
            ok = np.isfinite(base) & (base != 0) & np.isfinite(diff)
            rel = np.where(ok, 100.0 * diff / np.where(ok, np.abs(base), 1.0), np.nan)
        out[f"Δ {lab}"] = np.where(np.isfinite(diff), diff, np.nan)
        out[f"Δ% {lab}"] = rel
    return out


def compare_figure(table: pd.DataFrame, labels: Sequence[str], *, max_metrics: int = 12):
    """Grouped bars of a :func:`compare` table: one panel per metric (at most ``max_metrics``),
    the controllers along x, one bar per folder (colours of :mod:`fuzzyflight.report.style`, in
    the order of ``labels``)."""
    from ..report.style import Colours, figure_style, legend_above, new_figure

    metrics = list(dict.fromkeys(zip(table.metric, table.unit)))[:max_metrics]
    colours = Colours()
    for lab in labels:
        colours(lab)
    ncol = min(3, len(metrics))
    nrow = math.ceil(len(metrics) / ncol)
    with figure_style():
        fig = new_figure(figsize=(3.3 * ncol + 0.6, 2.3 * nrow + 0.9))
        axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
        for ax, (m, u) in zip(axes, metrics):
            sel = table[(table.metric == m) & (table.unit == u)]
            ctrls = list(sel.controller)
            x = np.arange(len(ctrls))
            w = 0.8 / len(labels)
            for i, lab in enumerate(labels):
                ax.bar(x + (i - (len(labels) - 1) / 2) * w, sel[lab].to_numpy(dtype=float), w, **colours.line(lab))
            ax.set_xticks(x, ctrls, rotation=30 if len(ctrls) > 3 else 0, ha="right" if len(ctrls) > 3 else "center")
            ax.set_title(f"{m} [{u}]")
        for ax in axes[len(metrics) :]:
            ax.set_visible(False)
        legend_above(fig, [axes[0]], ncol=min(len(labels), 4))
        fig.subplots_adjust(hspace=0.6 + 0.2 * (max(len(c) for c in table.controller) > 8), wspace=0.35)
        return fig


def plot_folder(run: RunResults, signals: Sequence[str], controllers: Sequence[str] | None = None):
    """The ``signals`` (short or full names) of ``run``'s controllers against time, in the project's
    figure style (:func:`fuzzyflight.report.figures.plot_signals`, references dashed).

    Raises
    ------
    ConfigError
        An unknown controller or signal (with the closest known name).
    """
    from ..core.run_setup import resolve_signal
    from ..report.figures import plot_signals

    trajs = run.select(controllers)
    if not signals:
        raise ConfigError("give one or more signals to plot", source=str(run.path))
    known = run.signals()
    keys = []
    for s in signals:
        try:
            keys.append(resolve_signal(s, known))
        except ConfigError as e:
            raise ConfigError(_signal_hint(s, known) or e.detail, source=str(run.path)) from None
    return plot_signals(trajs, keys)


def _signal_hint(name: str, known: list[str]) -> str | None:
    """For a name close to a known short name (``m_hatt``), the message that names it."""
    import difflib

    short = {k.split(".", 1)[-1]: k for k in known}
    close = difflib.get_close_matches(name, list(short), n=1, cutoff=0.6)
    if name in short or not close:
        return None
    return f"no signal named {name!r}; did you mean {close[0]!r} ({short[close[0]]})? known: {', '.join(known)}"

"""Figures of a run result, drawn from the results in memory (never simulating).

Every figure uses :mod:`fuzzyflight.report.style`: one colour per controller, the reference
black and dashed, the legend above the axes. :func:`default_figures` returns
``{name: (Figure, caption)}``.

A plant's figure hook returns ``{name: figure}`` or ``{name: (figure, caption)}``, where a
figure is a :class:`~matplotlib.figure.Figure` or a function of no arguments that draws one:
``fuzzyflight run`` draws such a figure only when it saves it, in whichever of its two processes
is free (see ``fuzzyflight.experiments``), so the drawing of the figures is shared too. A
drawing function runs in a forked process: it may use matplotlib and NumPy values only (compute
anything that needs JAX in the hook itself).
"""

from __future__ import annotations

import numpy as np

from .style import REFERENCE, Colours, figure_style, legend_above, new_figure


def _label(traj, key: str) -> str:
    name = key.split(".", 1)[-1]
    return f"{name} [{traj.unit(key)}]"


def plot_signals(trajectories, signals, *, ax=None, reference=True, title=None, t_range=None, colours=None):
    """Plot ``signals`` of several runs against time; one subplot per signal unless ``ax`` is given.

    With ``reference=True`` the ``ref.<name>`` of a ``state.<name>`` signal is drawn dashed black.
    Returns the figure.
    """
    colours = colours or Colours([tr.name for tr in trajectories])
    with figure_style():
        if ax is None:
            fig = new_figure(figsize=(6.4, 1.7 * len(signals) + 0.9))
            axes = list(fig.subplots(len(signals), 1, sharex=True, squeeze=False)[:, 0])
        else:
            fig, axes = ax.figure, [ax] * len(signals)
        first = trajectories[0]
        for a, sig in zip(axes, signals):
            key = first.resolve(sig)
            for tr in trajectories:
                if key in tr.signals:
                    a.plot(tr.t, tr[key], **colours.line(tr.name))
            short = key.split(".", 1)[-1]
            if reference and key.startswith(("state.", "meas.")) and f"ref.{short}" in first.signals:
                a.plot(first.t, first[f"ref.{short}"], label="reference", **REFERENCE)
            a.set_ylabel(_label(first, key))
            if t_range is not None:
                a.set_xlim(*t_range)
        axes[-1].set_xlabel("t [s]")
        if ax is None:
            legend_above(fig, axes)
        else:
            ax.legend(loc="best")
        if title:
            fig.suptitle(title) if ax is None else ax.set_title(title)
        return fig


def _varies(tr, key: str) -> bool:
    v = np.asarray(tr[key])
    return bool(v.size) and float(np.ptp(v)) > 0.0


def effort_accuracy(result, colours: Colours, accuracy: str, effort: str):
    """Scatter of ``accuracy`` against ``effort`` over the noise seeds of ``result`` (one point a
    run), with a least-squares line per controller; from :attr:`RunResult.seed_metrics`."""
    df = result.seed_metrics
    with figure_style():
        fig = new_figure(figsize=(5.4, 3.8))
        ax = fig.subplots()
        for name in result.trajectories:
            sel = df[df.controller == name]
            xs = sel[sel.metric == effort].sort_values("seed").value.to_numpy(dtype=float)
            ys = sel[sel.metric == accuracy].sort_values("seed").value.to_numpy(dtype=float)
            ok = np.isfinite(xs) & np.isfinite(ys)
            xs, ys = xs[ok], ys[ok]
            ax.scatter(xs, ys, s=16, color=colours(name), label=name)
            if len(xs) > 2 and np.ptp(xs) > 0:
                k = np.polyfit(xs, ys, 1)
                xx = np.linspace(xs.min(), xs.max(), 10)
                ax.plot(xx, np.polyval(k, xx), color=colours(name), lw=0.8, label="_fit")
        unit = lambda m: df[df.metric == m].unit.iloc[0]  # noqa: E731
        ax.set_xlabel(f"{effort} [{unit(effort)}]")
        ax.set_ylabel(f"{accuracy} [{unit(accuracy)}]")
        legend_above(fig, [ax])
        return fig


def _spread_metrics(result) -> tuple[str, str] | None:
    """(accuracy, effort) metric names for the effort–accuracy scatter, if the scenario has both."""
    if result.seed_metrics is None or len(result.seeds) < 3:
        return None
    acc = eff = None
    for spec in result.scenario.spec.metrics:
        name = (
            spec.aggregate_name
            if spec.aggregate is not None
            else f"{spec.name or spec.kind}_{spec.signals[0].split('.', 1)[-1]}"
        )
        if spec.kind == "rmse" and acc is None:
            acc = name
        if spec.kind == "control_energy" and eff is None:
            eff = name
    return (acc, eff) if acc and eff else None


def colours_of(result) -> Colours:
    """The controller colours of a result (the same for every figure hook that asks)."""
    return Colours(list(result.trajectories))


def default_figures(result) -> dict:
    """Tracking, command and telemetry figures of any scenario, and the plant's own figures.

    Returns ``{name: (Figure, caption)}``; a figure is made only when it has something to show
    (telemetry that never changes is left out). A plant figure named like a generic one
    (``tracking``, ``inputs``, ...) replaces it, and the generic one is not drawn.
    """
    out = {}
    for name, (draw, caption) in figure_drawers(result).items():
        with figure_style():
            out[name] = (draw(), caption)
    return out


def figure_drawers(result) -> dict:
    """:func:`default_figures` not drawn yet: ``{name: (draw, caption)}``, ``draw()`` → Figure
    (call it in :func:`~.style.figure_style`). Plant figures their hook returned drawn are
    drawn already."""
    from ..core import registry

    colours = colours_of(result)
    trajs = list(result.trajectories.values())
    first = trajs[0]
    sc = result.scenario
    own: dict = {}
    for hook in registry.figure_hook(sc.spec.plant.name):
        with figure_style():
            made = hook(result)
        for k, v in made.items():
            fig, caption = v if isinstance(v, tuple) else (v, k.replace("_", " "))
            own[k] = (fig if callable(fig) else (lambda fig=fig: fig), caption)
    figs: dict = {}

    def put(name: str, applies, entry) -> None:
        """The plant's figure ``name`` if it has one, else the generic one when it applies
        (``entry()`` → ``(draw, caption)``: the caption may need what ``applies`` checked)."""
        if name in own:
            figs[name] = own.pop(name)
        elif applies:
            figs[name] = entry()

    tracked: list[str] = []
    for spec in sc.spec.metrics:
        if spec.references:
            for s in spec.signals:
                key = first.resolve(s)
                if key.startswith(("state.", "meas.")) and key not in tracked:
                    tracked.append(key)
    put(
        "tracking",
        tracked,
        lambda: (
            lambda: plot_signals(trajs, tracked[:6], colours=colours),
            f"Tracked signals of every controller against the reference (dashed), {sc.name}, seed {result.seed}.",
        ),
    )
    cmds = [k for k in first.signals if k.startswith("input.")]
    put(
        "inputs",
        cmds,
        lambda: (
            lambda: plot_signals(trajs, cmds[:8], reference=False, colours=colours),
            "Inputs applied to the plant (after saturation and input disturbances).",
        ),
    )
    tel = [k for k in first.signals if k.startswith("tel.") and any(k in tr.signals and _varies(tr, k) for tr in trajs)]
    for i in range(0, len(tel), 6):  # six signals per figure
        part = tel[i : i + 6]
        runs = [tr for tr in trajs if all(k in tr.signals for k in part)]
        figs[f"telemetry_{i // 6 + 1}"] = (
            lambda runs=runs, part=part: plot_signals(runs, part, reference=False, colours=colours),
            "Controller telemetry: " + ", ".join(k.split(".", 1)[1] for k in part) + " (signals that never "
            "change are left out).",
        )
    spread = _spread_metrics(result)
    put(
        "effort_accuracy",
        spread is not None,
        lambda: (
            lambda: effort_accuracy(result, colours, *spread),
            f"{spread[0]} against {spread[1]}: one point per sensor-noise seed ({len(result.seeds)} seeds: "
            f"{', '.join(map(str, result.seeds))}), least-squares line per controller.",
        ),
    )
    figs.update(own)
    return figs


__all__ = ["colours_of", "default_figures", "effort_accuracy", "figure_drawers", "plot_signals"]

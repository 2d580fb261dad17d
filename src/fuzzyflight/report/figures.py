"""Publication-style figures of trajectories (matplotlib, Agg backend)."""

from __future__ import annotations

from typing import Callable

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STYLE = {
    "figure.dpi": 110,
    "savefig.dpi": 150,
    "font.size": 9,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.frameon": False,
    "lines.linewidth": 1.3,
}

def _label(traj, key: str) -> str:
    name = key.split(".", 1)[-1]
    return f"{name} [{traj.unit(key)}]"


def plot_signals(trajectories, signals, *, ax=None, reference=True, title=None, t_range=None):
    """Plot ``signals`` of several runs against time; one subplot per signal unless ``ax`` is given.

    With ``reference=True`` the ``ref.<name>`` of a ``state.<name>`` signal is drawn dashed.
    Returns the figure.
    """
    with plt.rc_context(STYLE):
        if ax is None:
            fig, axes = plt.subplots(len(signals), 1, sharex=True, figsize=(6.4, 1.9 * len(signals) + 0.6),
                                     squeeze=False)
            axes = axes[:, 0]
        else:
            fig, axes = ax.figure, [ax] * len(signals)
        first = trajectories[0]
        for a, sig in zip(axes, signals):
            key = first.resolve(sig)
            for tr in trajectories:
                a.plot(tr.t, tr[key], label=tr.name)
            short = key.split(".", 1)[-1]
            if reference and key.startswith(("state.", "meas.")) and f"ref.{short}" in first.signals:
                a.plot(first.t, first[f"ref.{short}"], "k--", lw=1.0, label="reference")
            a.set_ylabel(_label(first, key))
            if t_range is not None:
                a.set_xlim(*t_range)
        axes[-1].set_xlabel("t [s]")
        axes[0].legend(loc="best", fontsize=8, ncol=min(len(trajectories) + 1, 4))
        if title:
            axes[0].set_title(title)
        fig.tight_layout()
        return fig


def default_figures(result) -> dict:
    """Tracking, command and telemetry figures for any scenario (``{name: Figure}``)."""
    trajs = list(result.trajectories.values())
    first = trajs[0]
    figs = {}
    tracked: list[str] = []
    for spec in result.scenario.spec.metrics:
        if spec.references:
            for s in spec.signals:
                key = first.resolve(s)
                if key not in tracked:
                    tracked.append(key)
    if tracked:
        figs["tracking"] = plot_signals(trajs, tracked, title=f"{result.scenario.name}: tracking")
    cmds = [k for k in first.signals if k.startswith("input.")]
    if cmds:
        figs["inputs"] = plot_signals(trajs, cmds[:8], reference=False, title="applied inputs")
    tel = [k for k in first.signals if k.startswith("tel.")]
    have = [tr for tr in trajs if all(k in tr.signals for k in tel)]
    for i in range(0, len(tel), 6):  # six signals per figure
        figs[f"telemetry_{i // 6 + 1}"] = plot_signals(have, tel[i:i + 6], reference=False, title="telemetry")
    from .. import registry

    for hook in registry.figure_hook(first.meta.get("plant", "")):
        figs.update(hook(result))
    return figs

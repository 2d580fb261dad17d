"""Figures of the seed-001 runs (imported only when a report is drawn): angle tracking,
torques with their limits, the horizon N_p(t), the weight W(t), d̂ against the true d,
and the UKF estimates against the truth."""

from __future__ import annotations

import numpy as np

from fuzzyflight.report.style import new_figure

AXES = ("phi", "theta", "psi")
INPUTS = ("tau_phi", "tau_theta", "tau_psi")
DIST = ("d_phi", "d_theta", "d_psi")


def _grid(trajs, rows, title):
    fig = new_figure(figsize=(8, 2.2 * len(rows)))
    axs = fig.subplots(len(rows), 1, sharex=True)
    axs = np.atleast_1d(axs)
    for ax, (label, draw) in zip(axs, rows):
        for tr in trajs:
            draw(ax, tr)
        ax.set_ylabel(label)
    axs[-1].set_xlabel("t [s]")
    axs[0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def figures(result) -> dict:
    """Report hook: ``{name: Figure}`` for the runs of ``result``."""
    trajs = list(result.trajectories.values())
    lims = np.asarray(result.scenario.true_plant().torque_limits())  # N·m, the simulated airframe

    def line(sig, ref=None):
        def draw(ax, tr):
            ax.plot(tr.t, tr[sig], label=tr.name)
            if ref is not None and tr is trajs[0]:
                ax.plot(tr.t, tr[ref], "k--", lw=0.8, label="reference")

        return draw

    out = {
        "angles": _grid(trajs, [(f"{a} [rad]", line(f"state.{a}", f"ref.{a}")) for a in AXES], "angle tracking"),
        "torques": _grid(trajs, [(f"{u} [N·m]", line(f"input.{u}")) for u in INPUTS], "torques (limits dashed)"),
        "horizon_weight": _grid(trajs, [("N_p", line("tel.Np")), ("W", line("tel.W"))], "horizon and weight"),
        "disturbance": _grid(trajs, [(f"d̂ {a} [N·m]", line(f"tel.d_hat_{a}")) for a in AXES], "disturbance estimates"),
        "ukf": _grid(
            trajs,
            [(f"{s}", line(f"tel.x_hat_{s}", f"state.{s}")) for s in ("phi", "p", "q", "r")],
            "UKF estimates (dashed: truth of the first run)",
        ),
    }
    for ax, lim in zip(out["torques"].axes, lims):
        ax.axhline(lim, color="k", ls="--", lw=0.8)
        ax.axhline(-lim, color="k", ls="--", lw=0.8)
    return out


def sensitivity_heatmap(df):
    """Heatmap of the α × γ sensitivity (:func:`~fuzzyflight.quadrotor.attitude.sensitivity`'s
    DataFrame: rows α, columns γ, median total RMSE [rad]), each cell labelled."""
    fig = new_figure(figsize=(5.5, 4.5))
    ax = fig.subplots()
    z = df.to_numpy(dtype=float)
    im = ax.imshow(z, origin="lower", cmap="viridis", aspect="auto")
    ax.set_xticks(range(z.shape[1]), [f"{g:g}" for g in df.columns])
    ax.set_yticks(range(z.shape[0]), [f"{a:g}" for a in df.index])
    ax.set_xlabel("discount γ")
    ax.set_ylabel("learning rate α")
    for (i, j), v in np.ndenumerate(z):
        ax.text(j, i, f"{v:.3f}", ha="center", va="center", fontsize=7, color="w")
    fig.colorbar(im, ax=ax, label="median total RMSE [rad]")
    ax.set_title("do-afsmpc: sensitivity to α and γ")
    fig.tight_layout()
    return fig

"""Report figures of seed 002 (imported only when a report is drawn): control inputs with their
limits, velocity and altitude tracking with errors, γ/θ/Q, the flexible states, the auxiliary
states χ and the adapted parameters ϑ̂ — the seed's Figures 1–11, one curve per controller."""

from __future__ import annotations

import numpy as np

from fuzzyflight.report.style import new_figure

R2D = 180.0 / np.pi


def _axes(n, title):
    fig = new_figure(figsize=(7.5, 2.1 * n + 0.6))
    ax = fig.subplots(n, 1, sharex=True, squeeze=False)
    fig.suptitle(title)
    ax[-1, 0].set_xlabel("t [s]")
    return fig, ax[:, 0]


def fig_inputs(trajs, plant):
    fig, ax = _axes(2, "control inputs (applied; dashed: limits)")
    for name, tr in trajs.items():
        ax[0].plot(tr.t, tr["input.Phi"], label=name)
        ax[1].plot(tr.t, tr["input.delta_e"] * R2D, label=name)
    for a, lo, hi, k in ((ax[0], plant.Phi_min, plant.Phi_max, 1.0), (ax[1], plant.de_min, plant.de_max, R2D)):
        for v in (lo, hi):
            a.axhline(float(v) * k, color="k", ls="--", lw=0.8)
    ax[0].set_ylabel("Φ [-]")
    ax[1].set_ylabel("δe [deg]")
    ax[0].legend(fontsize=8)
    return fig


def fig_tracking(trajs, s, unit):
    fig, ax = _axes(2, f"{s} tracking and error")
    first = True
    for name, tr in trajs.items():
        if first:
            ax[0].plot(tr.t, tr[f"ref.{s}"], "k:", lw=0.8, label="command")
            ax[0].plot(tr.t, tr[f"tel.{s}_d"], "k--", lw=0.8, label="pre-filtered")
            first = False
        ax[0].plot(tr.t, tr[f"state.{s}"], label=name)
        ax[1].plot(tr.t, tr[f"state.{s}"] - tr[f"tel.{s}_d"], label=name)
    ax[0].set_ylabel(f"{s} [{unit}]")
    ax[1].set_ylabel(f"{s} − {s}_d [{unit}]")
    ax[0].legend(fontsize=8)
    return fig


def _stack(trajs, sigs, title):
    fig, ax = _axes(len(sigs), title)
    for name, tr in trajs.items():
        for a, (sig, lab, k) in zip(ax, sigs):
            a.plot(tr.t, tr[sig] * k, label=name)
            a.set_ylabel(lab)
    ax[0].legend(fontsize=8)
    return fig


def figures(result) -> dict:
    """Figure hook: ``{name: Figure}`` for the trajectories of ``result``."""
    trajs = result.trajectories
    plant = result.scenario.true_plant()
    return {
        "inputs": fig_inputs(trajs, plant),
        "velocity": fig_tracking(trajs, "V", "ft/s"),
        "altitude": fig_tracking(trajs, "h", "ft"),
        "angles": _stack(
            trajs,
            [("state.gamma", "γ [deg]", R2D), ("state.theta", "θ [deg]", R2D), ("state.Q", "Q [deg/s]", R2D)],
            "flight-path angle, pitch angle, pitch rate",
        ),
        "flexible": _stack(
            trajs, [(f"state.eta{i}", f"η{i} [ft·slug^0.5]", 1.0) for i in (1, 2, 3)], "flexible states"
        ),
        "auxiliary": _stack(
            trajs,
            [
                ("tel.chi_V", "χ_V [ft/s]", 1.0),
                ("tel.chi_1", "χ1 [rad]", 1.0),
                ("tel.chi_2", "χ2 [rad/s]", 1.0),
                ("tel.chi_3", "χ3 [rad/s²]", 1.0),
            ],
            "auxiliary states",
        ),
        "adaptive": _stack(
            trajs, [("tel.vartheta_V", "ϑ̂_V", 1.0), ("tel.vartheta_h", "ϑ̂_h", 1.0)], "adapted MLP parameters"
        ),
    }

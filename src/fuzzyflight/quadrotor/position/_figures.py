"""Report figures of the quadrotor scenarios (seed 000, Figs. 5–21 counterparts)."""

from __future__ import annotations

import dataclasses

import matplotlib.pyplot as plt
import numpy as np

from fuzzyflight.report.figures import STYLE
from ._metrics import event_times

COLORS = {"smc": "k", "flc": "tab:green", "aflc": "tab:red", "afflc": "tab:blue"}


def _c(name):
    return COLORS.get(name)


def _events(trajs):
    ev = set()
    for tr in trajs:
        ev.update(event_times(tr))
    return sorted(ev)


def fig_path_3d(trajs):
    fig = plt.figure(figsize=(6.0, 5.0))
    ax = fig.add_subplot(projection="3d")
    first = trajs[0]
    ax.plot(first["ref.x"], first["ref.y"], first["ref.z"], "k--", lw=1.0, label="reference")
    for tr in trajs:
        ax.plot(tr["state.x"], tr["state.y"], tr["state.z"], color=_c(tr.name), lw=1.0, label=tr.name)
    ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]"), ax.set_zlabel("z [m]")
    ax.legend(fontsize=7)
    ax.set_title("3-D path vs reference")
    return fig


def fig_tracking(trajs):
    ev = _events(trajs)
    ncol = 2 if ev else 1
    fig, axes = plt.subplots(3, ncol, figsize=(6.4 * ncol / 1.3, 6.0), squeeze=False,
                             gridspec_kw={"width_ratios": [2, 1]} if ev else None)
    first = trajs[0]
    zoom = (ev[0] - 1.0, min(ev[-1] + 6.0, first.t[-1])) if ev else None
    for i, a in enumerate("xyz"):
        for j in range(ncol):
            ax = axes[i, j]
            for tr in trajs:
                ax.plot(tr.t, tr[f"state.{a}"], color=_c(tr.name), lw=1.0, label=tr.name)
            ax.plot(first.t, first[f"ref.{a}"], "k--", lw=0.9, label="reference")
            if j == 1:
                ax.set_xlim(*zoom)
                m = (first.t >= zoom[0]) & (first.t <= zoom[1])
                vals = np.concatenate([tr[f"state.{a}"][m] for tr in trajs] + [first[f"ref.{a}"][m]])
                pad = 0.05 * (vals.max() - vals.min() + 1e-3)
                ax.set_ylim(vals.min() - pad, vals.max() + pad)
                for e in ev:
                    ax.axvline(e, color="0.6", lw=0.8, ls=":")
                ax.set_title("payload window" if i == 0 else "")
            else:
                ax.set_ylabel(f"{a} [m]")
        axes[-1, 0].set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=7, ncol=3)
    fig.tight_layout()
    return fig


def _stack_plot(trajs, sigs, labels, title, t_range=None):
    fig, axes = plt.subplots(len(sigs), 1, sharex=True, figsize=(6.4, 1.7 * len(sigs) + 0.6), squeeze=False)
    for ax, s, lab in zip(axes[:, 0], sigs, labels):
        for tr in trajs:
            if s in tr.signals:
                ax.plot(tr.t, tr[s], color=_c(tr.name), lw=0.8, label=tr.name)
        ax.set_ylabel(lab)
        if t_range:
            ax.set_xlim(*t_range)
    axes[0, 0].legend(fontsize=7, ncol=4)
    axes[0, 0].set_title(title)
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    return fig, axes[:, 0]


def fig_mass(trajs):
    fig, ax = plt.subplots(figsize=(6.4, 2.8))
    first = trajs[0]
    truth = first["param.m"] if "param.m" in first.signals else None
    if truth is not None:
        ax.plot(first.t, truth, "k", lw=1.6, label="true mass")
    for tr in trajs:
        if tr.name in ("aflc", "afflc"):
            ax.plot(tr.t, tr["tel.m_hat"], color=_c(tr.name), lw=1.0, label=f"m̂ {tr.name}")
    ax.set_xlabel("t [s]"), ax.set_ylabel("mass [kg]"), ax.legend(fontsize=7)
    ax.set_title("mass estimate vs true mass")
    fig.tight_layout()
    return fig


def fig_membership(ctrl):
    fis = ctrl.fis
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(8.0, 2.8))
    zn = np.linspace(-1, 1, 401)
    zmax, g0, g1 = float(ctrl.z_max), float(ctrl.gamma_min), float(ctrl.gamma_max)
    for name, mf in zip(fis.inputs[0].term_names, fis.inputs[0].terms):
        a1.plot(zn * zmax, np.asarray(mf(zn)), label=name)
    a1.set_xlabel("Z [m/s]"), a1.set_ylabel("μ"), a1.legend(fontsize=7, ncol=5), a1.set_title("input sets")
    y = np.linspace(0, 1, 401)
    for name, mf in zip(fis.outputs[0].term_names, fis.outputs[0].terms):
        a2.plot(g0 + (g1 - g0) * y, np.asarray(mf(y)), label=name)
    a2.set_xlabel("γ"), a2.legend(fontsize=7), a2.set_title("output sets")
    fig.tight_layout()
    return fig


def fig_gamma_curve(ctrl):
    fig, ax = plt.subplots(figsize=(5.0, 3.0))
    z = np.linspace(-1.5, 1.5, 601) * float(ctrl.z_max)
    ax.plot(z, np.asarray(ctrl.gamma_of(z)), color=_c("afflc"))
    ax.set_xlabel("Z [m/s]"), ax.set_ylabel("γ"), ax.set_title("γ(Z), centroid defuzzification")
    fig.tight_layout()
    return fig


def fig_gamma_surface(ctrl):
    fig = plt.figure(figsize=(6.0, 4.6))
    ax = fig.add_subplot(projection="3d")
    zm = float(ctrl.z_max)
    e = np.linspace(-zm, zm, 41) / float(ctrl.c1)
    de = np.linspace(-zm, zm, 41) / float(ctrl.c2)
    E, D = np.meshgrid(e, de)
    G = np.asarray(ctrl.gamma_of((float(ctrl.c1) * E + float(ctrl.c2) * D).ravel())).reshape(E.shape)
    ax.plot_surface(E, D, G, cmap="viridis", lw=0)
    ax.set_xlabel("e_z [m]"), ax.set_ylabel("ė_z [m/s]"), ax.set_zlabel("γ")
    ax.set_title("γ(e, ė) with Z = c1 e + c2 ė")
    return fig


def effort_accuracy(result, seeds):
    """(controller, rmse_3d, control energy) for ``seeds`` noise seeds per controller (batched)."""
    from fuzzyflight.metrics import control_energy, rmse
    from fuzzyflight.sim import simulate_batch

    sc = result.scenario
    plant = sc.true_plant()
    setup = sc.setup(plant)
    setup = dataclasses.replace(setup, timing=dataclasses.replace(setup.timing, unroll=1))
    out = []
    for name in result.trajectories:
        b = simulate_batch(plant, sc.controller(name), setup, list(range(100, 100 + seeds)))
        for tr in b.runs():
            p = np.stack([tr[f"state.{a}"] for a in "xyz"], -1)
            r = np.stack([tr[f"ref.{a}"] for a in "xyz"], -1)
            en = sum(float(control_energy(tr.t, tr[f"input.Omega{i}"])) for i in range(1, 5))
            out.append((name, float(rmse(tr.t, p, r)), en))
    return out


def fig_effort_accuracy(points):
    fig, ax = plt.subplots(figsize=(5.4, 3.6))
    for name in dict.fromkeys(p[0] for p in points):
        xs = np.array([p[2] for p in points if p[0] == name])
        ys = np.array([p[1] for p in points if p[0] == name])
        ax.scatter(xs, ys, color=_c(name), s=14, label=name)
        if len(xs) > 1 and np.ptp(xs) > 0:
            k = np.polyfit(xs, ys, 1)
            xx = np.linspace(xs.min(), xs.max(), 10)
            ax.plot(xx, np.polyval(k, xx), color=_c(name), lw=0.8)
    ax.set_xlabel("control energy Σ∫Ω_i² dt [(rad/s)²·s]"), ax.set_ylabel("RMS 3-D error [m]")
    ax.set_title(f"effort vs accuracy ({len(points)} runs, sensor-noise seeds)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def quadrotor_figures(result, *, scatter_seeds: int = 4) -> dict:
    """All quadrotor figures for a run result (``{name: Figure}``)."""
    trajs = list(result.trajectories.values())
    figs = {}
    with plt.rc_context(STYLE):
        figs["path_3d"] = fig_path_3d(trajs)
        figs["tracking_xyz"] = fig_tracking(trajs)
        figs["rotor_speeds"] = _stack_plot(trajs, [f"input.Omega{i}" for i in range(1, 5)],
                                           [f"Ω{i} [rad/s]" for i in range(1, 5)], "rotor speeds")[0]
        figs["attitude"] = _stack_plot(trajs, ["state.phi", "state.theta", "state.psi"],
                                       ["φ [rad]", "θ [rad]", "ψ [rad]"], "roll, pitch, yaw")[0]
        figs["gamma"] = _stack_plot([t for t in trajs if t.name in ("aflc", "afflc")] or trajs, ["tel.gamma"],
                                    ["γ"], "adaptation gain γ(t)")[0]
        figs["mass_estimate"] = fig_mass(trajs)
        ctrl = result.scenario.controller("afflc")
        figs["membership"] = fig_membership(ctrl)
        figs["gamma_curve"] = fig_gamma_curve(ctrl)
        figs["gamma_surface"] = fig_gamma_surface(ctrl)
        if scatter_seeds > 0 and any(s > 0 for s in result.scenario.spec.noise.values()):
            figs["effort_accuracy"] = fig_effort_accuracy(effort_accuracy(result, scatter_seeds))
    return figs

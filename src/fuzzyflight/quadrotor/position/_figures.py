"""Report figures of the quadrotor scenarios (seed 000, Figs. 5–21 counterparts).

Drawn from the run result in memory (never simulating), in the style of
:mod:`fuzzyflight.report.style`, as figures outside pyplot (:func:`~fuzzyflight.report.style.new_figure`);
the hook returns before matplotlib is loaded (the figures are drawn when they are saved). A figure
is made only when it applies: γ(t) only for
controllers whose γ changes, the mass estimate only for controllers that estimate it, the γ
membership/curve/surface plots only for controllers with a fuzzy γ system (``afflc``).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from fuzzyflight.report.figures import colours_of
from fuzzyflight.report.style import EVENT, REFERENCE, TRUTH, fixed_layout, legend_above, new_figure

from ._controllers import AFFLC
from ._metrics import event_times


def _events(trajs):
    ev = set()
    for tr in trajs:
        ev.update(event_times(tr))
    return sorted(ev)


def fig_path_3d(trajs, col):
    fig = new_figure(figsize=(6.0, 5.0))
    ax = fig.add_subplot(projection="3d")
    first = trajs[0]
    for tr in trajs:
        ax.plot(tr["state.x"], tr["state.y"], tr["state.z"], **col.line(tr.name, lw=1.0))
    ax.plot(first["ref.x"], first["ref.y"], first["ref.z"], label="reference", **REFERENCE)
    ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]"), ax.set_zlabel("z [m]")
    legend_above(fig, [ax])
    return fig


def fig_tracking(trajs, col):
    ev = _events(trajs)
    ncol = 2 if ev else 1
    fig = new_figure(figsize=(6.4 * ncol / 1.3, 6.4))
    axes = fig.subplots(3, ncol, squeeze=False, gridspec_kw={"width_ratios": [2, 1]} if ev else None)
    first = trajs[0]
    zoom = (ev[0] - 1.0, min(ev[-1] + 6.0, first.t[-1])) if ev else None
    for i, a in enumerate("xyz"):
        for j in range(ncol):
            ax = axes[i, j]
            for tr in trajs:
                ax.plot(tr.t, tr[f"state.{a}"], **col.line(tr.name, lw=1.0))
            ax.plot(first.t, first[f"ref.{a}"], label="reference", **REFERENCE)
            if j == 1:
                ax.set_xlim(*zoom)
                m = (first.t >= zoom[0]) & (first.t <= zoom[1])
                vals = np.concatenate([tr[f"state.{a}"][m] for tr in trajs] + [first[f"ref.{a}"][m]])
                pad = 0.05 * (vals.max() - vals.min() + 1e-3)
                ax.set_ylim(vals.min() - pad, vals.max() + pad)
                for e in ev:
                    ax.axvline(e, **EVENT)
            else:
                ax.set_ylabel(f"{a} [m]")
        axes[-1, 0].set_xlabel("t [s]")
    legend_above(fig, [axes[0, 0]])
    return fig


def _stack_plot(trajs, sigs, labels, col):
    fig = new_figure(figsize=(6.4, 1.6 * len(sigs) + 0.9))
    axes = fig.subplots(len(sigs), 1, sharex=True, squeeze=False)
    for ax, s, lab in zip(axes[:, 0], sigs, labels):
        for tr in trajs:
            if s in tr.signals:
                ax.plot(tr.t, tr[s], **col.line(tr.name, lw=0.8))
        ax.set_ylabel(lab)
    axes[-1, 0].set_xlabel("t [s]")
    legend_above(fig, list(axes[:, 0]))
    return fig


def fig_mass(trajs, col):
    fig = new_figure(figsize=(6.4, 3.0))
    ax = fig.subplots()
    first = trajs[0]
    for tr in trajs:
        ax.plot(tr.t, tr["tel.m_hat"], **col.line(tr.name, lw=1.0))
    if "param.m" in first.signals:
        ax.plot(first.t, first["param.m"], label="true mass", **TRUTH)
    ax.set_xlabel("t [s]"), ax.set_ylabel("mass [kg]")
    legend_above(fig, [ax])
    return fig


_ZN = np.linspace(-1.0, 1.0, 401)  # normalised Z for the input sets
_YN = np.linspace(0.0, 1.0, 401)  # normalised γ for the output sets
_ZC = np.linspace(-1.5, 1.5, 601)  # γ(Z) curve, in units of Z_max
_NS = 41  # γ surface grid


@jax.jit
def _gamma_data(ctrl):
    """Everything the γ figures of one AFFLC draw, in one compiled call (eager evaluation of the
    fuzzy system costs seconds)."""
    fis, zm = ctrl.fis, ctrl.z_max
    e = jnp.linspace(-1.0, 1.0, _NS) * zm / ctrl.c1
    de = jnp.linspace(-1.0, 1.0, _NS) * zm / ctrl.c2
    E, D = jnp.meshgrid(e, de)
    return dict(
        mf_in=jnp.stack([mf(jnp.asarray(_ZN)) for mf in fis.inputs[0].terms]),
        mf_out=jnp.stack([mf(jnp.asarray(_YN)) for mf in fis.outputs[0].terms]),
        curve=ctrl.gamma_of(jnp.asarray(_ZC) * zm),
        E=E,
        D=D,
        G=ctrl.gamma_of((ctrl.c1 * E + ctrl.c2 * D).ravel()).reshape(E.shape),
    )


def fig_membership(data):
    fig = new_figure(figsize=(8.0, 3.0))
    a1, a2 = fig.subplots(1, 2)
    zmax, g0, g1 = data["z_max"], data["gamma_min"], data["gamma_max"]
    for name, mu in zip(data["terms_in"], data["mf_in"]):
        a1.plot(_ZN * zmax, mu, label=name)
    a1.set_xlabel("Z [m/s]"), a1.set_ylabel("μ"), a1.set_title("input sets")
    a1.legend(loc="lower center", bbox_to_anchor=(0.5, 1.08), ncol=5)
    for name, mu in zip(data["terms_out"], data["mf_out"]):
        a2.plot(g0 + (g1 - g0) * _YN, mu, label=name)
    a2.set_xlabel("γ"), a2.set_title("output sets")
    a2.legend(loc="lower center", bbox_to_anchor=(0.5, 1.08), ncol=3)
    fixed_layout(fig, top=0.65)
    return fig


def fig_gamma_curve(data, colour):
    fig = new_figure(figsize=(5.0, 3.0))
    ax = fig.subplots()
    ax.plot(_ZC * data["z_max"], data["curve"], color=colour)
    ax.set_xlabel("Z [m/s]"), ax.set_ylabel("γ")
    fixed_layout(fig)
    return fig


def fig_gamma_surface(data):
    fig = new_figure(figsize=(6.0, 4.6))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(data["E"], data["D"], data["G"], cmap="viridis", lw=0)
    ax.set_xlabel("e_z [m]"), ax.set_ylabel("ė_z [m/s]"), ax.set_zlabel("γ")
    fig.subplots_adjust(left=0.0, right=0.95, bottom=0.02, top=0.98)
    return fig


def _gamma_figure_data(ctrl) -> dict:
    """NumPy and Python values of everything the γ figures of one AFFLC draw (the drawing may run
    in a forked process, which must not call JAX)."""
    from fuzzyflight.runtime import executables as _executables

    data = jax.device_get(_executables.call(f"{__name__}._gamma_data", _gamma_data, ctrl))  # stored: not traced
    fis = ctrl.fis
    return {
        **data,
        "z_max": float(ctrl.z_max),
        "gamma_min": float(ctrl.gamma_min),
        "gamma_max": float(ctrl.gamma_max),
        "terms_in": tuple(fis.inputs[0].term_names),
        "terms_out": tuple(fis.outputs[0].term_names),
    }


def quadrotor_figures(result) -> dict:
    """The quadrotor figures that apply to ``result``: ``{name: (draw, caption)}``, each ``draw()``
    a Figure (drawn when it is saved; see :mod:`fuzzyflight.report.figures`)."""
    trajs = list(result.trajectories.values())
    col = colours_of(result)
    sc = result.scenario.name
    figs = {
        "path_3d": (lambda: fig_path_3d(trajs, col), f"3-D path of every controller and the reference (dashed), {sc}."),
        "tracking": (
            lambda: fig_tracking(trajs, col),
            "x, y, z against the reference (dashed)"
            + ("; right: zoom on the parameter events (dotted lines)." if _events(trajs) else "."),
        ),
        "inputs": (
            lambda: _stack_plot(
                trajs, [f"input.Omega{i}" for i in range(1, 5)], [f"Ω{i} [rad/s]" for i in range(1, 5)], col
            ),
            "Applied rotor speeds Ω1–Ω4.",
        ),
        "attitude": (
            lambda: _stack_plot(
                trajs, ["state.phi", "state.theta", "state.psi"], ["φ [rad]", "θ [rad]", "ψ [rad]"], col
            ),
            "Roll, pitch and yaw angles.",
        ),
    }
    adaptive = [t for t in trajs if "tel.gamma" in t.signals and np.ptp(t["tel.gamma"]) > 0]
    if adaptive:
        figs["gamma"] = (
            lambda: _stack_plot(adaptive, ["tel.gamma"], ["γ"], col),
            "Adaptation gain γ(t) of the controllers whose γ changes: " + ", ".join(t.name for t in adaptive) + ".",
        )
    estimating = [t for t in trajs if "tel.m_hat" in t.signals and np.ptp(t["tel.m_hat"]) > 0]
    if estimating:
        figs["mass_estimate"] = (
            lambda: fig_mass(estimating, col),
            "Mass estimate m̂ of " + ", ".join(t.name for t in estimating) + " against the true mass (dash-dotted).",
        )
    for name, ctrl in result.controllers.items():
        if isinstance(ctrl, AFFLC):  # the figures of a fuzzy γ system, with the gains it ran with
            sfx = "" if name == "afflc" else f"_{name}"
            data, colour = _gamma_figure_data(ctrl), col(name)
            figs[f"membership{sfx}"] = (
                lambda data=data: fig_membership(data),
                f"{name}: membership functions of the γ system (input Z, output γ).",
            )
            figs[f"gamma_curve{sfx}"] = (
                lambda data=data, colour=colour: fig_gamma_curve(data, colour),
                f"{name}: γ(Z), centroid defuzzification.",
            )
            figs[f"gamma_surface{sfx}"] = (
                lambda data=data: fig_gamma_surface(data),
                f"{name}: γ(e_z, ė_z) with Z = c1 e + c2 ė.",
            )
    return figs

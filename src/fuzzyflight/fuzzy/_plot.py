"""Plots (matplotlib, Agg backend, PNG): membership functions, control curve/surface, rule firing."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_variable(var, ax=None, n: int = 301):
    """Membership functions of a :class:`Variable` over its range; returns the Axes."""
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3))
    lo, hi = (float(r) for r in np.asarray(var.range))
    x = np.linspace(lo, hi, n)
    for name, mf in zip(var.term_names, var.terms):
        if mf.kind in ("constant", "linear"):
            continue
        ax.plot(x, np.asarray(mf(x)), label=name)
    ax.set_xlabel(var.name)
    ax.set_ylabel("membership μ")
    ax.set_ylim(-0.02, 1.05)
    ax.legend(fontsize="small", loc="best")
    return ax


def plot_memberships(fis, path) -> Path:
    """All input and (Mamdani) output variables, one panel each, saved as PNG."""
    plt = _plt()
    vs = list(fis.inputs) + [v for v in fis.outputs if all(m.kind not in ("constant", "linear") for m in v.terms)]
    fig, axes = plt.subplots(len(vs), 1, figsize=(6, 2.4 * len(vs)), squeeze=False)
    for v, ax in zip(vs, axes[:, 0]):
        plot_variable(v, ax)
    fig.suptitle(fis.name)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path)


def grid_inputs(fis, n: int = 41, fixed=None):
    """Sweep grid over the first one or two inputs (others at ``fixed`` or mid-range)."""
    rngs = [tuple(float(r) for r in np.asarray(v.range)) for v in fis.inputs]
    mids = [0.5 * (a + b) for a, b in rngs] if fixed is None else list(fixed)
    axes = [np.linspace(*rngs[j], n) for j in range(min(2, len(rngs)))]
    mesh = np.meshgrid(*axes, indexing="ij")
    pts = np.tile(np.asarray(mids, dtype=float), (mesh[0].size, 1))
    for j, m in enumerate(mesh):
        pts[:, j] = m.ravel()
    return axes, pts


def plot_control(fis, path, n: int = 41, output: int = 0) -> Path:
    """Input–output curve (1 input) or surface (≥ 2 inputs; first two swept) of one output."""
    from ._system import evaluate

    plt = _plt()
    axes, pts = grid_inputs(fis, n)
    out = np.asarray(evaluate(fis, pts))[:, output]
    oname = fis.outputs[output].name
    if len(axes) == 1:
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(axes[0], out)
        ax.set_xlabel(fis.inputs[0].name)
        ax.set_ylabel(oname)
        ax.grid(True, alpha=0.3)
    else:
        fig = plt.figure(figsize=(7, 5))
        ax = fig.add_subplot(projection="3d")
        A, B = np.meshgrid(*axes, indexing="ij")
        ax.plot_surface(A, B, out.reshape(A.shape), cmap="viridis")
        ax.set_xlabel(fis.inputs[0].name)
        ax.set_ylabel(fis.inputs[1].name)
        ax.set_zlabel(oname)
    ax.set_title(f"{fis.name}: {oname}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path)


def plot_rule_firing(fis, x, path, output: int = 0) -> Path:
    """Rule firing strengths for one input and (Mamdani) the aggregated output set."""
    from ._io import format_rule
    from ._mamdani import MamdaniSystem, aggregate
    from ._system import evaluate, rule_firing

    plt = _plt()
    x = np.atleast_1d(np.asarray(x, dtype=float))
    w = np.asarray(rule_firing(fis, x))
    labels = [format_rule(r, fis.inputs, fis.outputs) for r in fis.rules]
    mam = isinstance(fis, MamdaniSystem)
    fig, axes = plt.subplots(1, 2 if mam else 1, figsize=(11 if mam else 7, 0.35 * len(w) + 2), squeeze=False)
    ax = axes[0, 0]
    ax.barh(range(len(w)), w)
    ax.set_yticks(range(len(w)), labels, fontsize="x-small")
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel("firing strength")
    if mam:
        y, mu = aggregate(fis, x)[output]
        axes[0, 1].fill_between(np.asarray(y), np.asarray(mu), alpha=0.5)
        val = float(np.asarray(evaluate(fis, x))[output])
        axes[0, 1].axvline(val, color="k", ls="--", label=f"{fis.outputs[output].name} = {val:.4g}")
        axes[0, 1].legend()
        axes[0, 1].set_xlabel(fis.outputs[output].name)
        axes[0, 1].set_ylabel("aggregated μ")
    fig.suptitle(f"{fis.name} at x = {list(x)}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return Path(path)

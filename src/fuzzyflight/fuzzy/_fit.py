"""Fuzzy systems learned from data: ANFIS hybrid learning (Jang 1993) and gradient fitting.

A system's trainable parameters are the membership-function parameters of its inputs (the
*premises*) and the term parameters of its outputs (the *consequents*: Sugeno ``constant`` /
``linear`` coefficients, or the output sets of a Mamdani system). Ranges, rule weights and the
rule structure are kept.

Methods (one epoch = one pass over the whole training set, batch learning):

``hybrid`` (Sugeno only; Jang 1993, §IV.B, eq. 19–24)
    Forward pass: with the premises fixed the output is linear in the consequents,
    ``y = Φ θ`` (Jang eq. 19); θ is the least-squares solution (eq. 20–22; computed with
    ``numpy.linalg.lstsq`` instead of Jang's recursive form, same minimiser). Backward pass: one
    gradient step on the premises for the squared error ``E = Σ_p (y_p − ŷ_p)²`` (eq. 9–12;
    gradient by ``jax.grad``, step by an optax optimiser, default Adam).
``adam``
    Every parameter (premises and consequents) by gradient steps of the mean squared error.
    The only method for a Mamdani system (centroid defuzzification on the sampled output universe
    is differentiable in the output sets' parameters; ``min``/``max`` operators have
    subgradients).

After every step the membership parameters are projected back onto valid ones (``_project``):
ordered kinds (``trimf``, ``trapmf``, ``smf``, ``zmf``, ``pimf``) are sorted, widths (``gaussmf``
σ, ``gbellmf`` a, ``gauss2mf`` σ₁, σ₂) are kept at least ``1e-6`` of the variable's range.

Early stopping (Jang 1993, §V; MATLAB ``anfis`` with checking data): the returned system is the
one of the epoch with the smallest check-set RMSE (the training RMSE without a check set); with
``patience`` the loop stops after that many epochs without a new check-set minimum.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any

import jax
import jax.flatten_util
import jax.numpy as jnp
import numpy as np
import pandas as pd

from fuzzyflight.core.errors import ConfigError

from ._membership import _ORDERED, membership
from ._sugeno import SugenoSystem, sugeno
from ._system import FuzzySystem, Variable

__all__ = ["FIT_METHODS", "FitResult", "fit", "grid_sugeno", "ndei"]

FIT_METHODS = ("hybrid", "adam")
_WIDTH = {"gaussmf": (0,), "gbellmf": (0,), "gauss2mf": (0, 2)}
_CONSEQUENTS = ("constant", "linear")  # Sugeno output terms (the output is linear in their parameters)


def ndei(y, y_hat) -> float:
    """Non-dimensional error index, RMSE / standard deviation of the target (Jang 1993, §V.D)."""
    y, y_hat = np.asarray(y, dtype=float), np.asarray(y_hat, dtype=float)
    return float(np.sqrt(np.mean((y - y_hat) ** 2)) / np.std(y))


def grid_sugeno(
    X,
    y,
    n_mfs: int | tuple[int, ...] = 2,
    *,
    kind: str = "gbellmf",
    output: str = "linear",
    input_names: tuple[str, ...] | None = None,
    output_name: str = "y",
    name: str = "anfis",
) -> SugenoSystem:
    """A first-guess Sugeno system on a grid partition of the data (MATLAB ``genfis1`` layout).

    Each input j gets ``n_mfs[j]`` sets of ``kind`` evenly spread over the data range
    ``[min X_j, max X_j]`` (``gbellmf``: centres at the grid points, half-width a = spacing/2,
    slope b = 2; ``gaussmf``: σ = spacing/(2√(2 ln 2)), i.e. the sets cross at 0.5); one rule per
    combination of input sets, each with its own output term (``linear``: zeros, ``constant``: the
    mean of ``y``).

    Parameters
    ----------
    X
        Inputs ``(N, n_in)``.
    y
        Targets ``(N,)``.
    n_mfs
        Sets per input (one number for all inputs, or one per input), each ≥ 2.
    """
    X = np.atleast_2d(np.asarray(X, dtype=float))
    y = np.asarray(y, dtype=float).reshape(-1)
    n_in = X.shape[1]
    counts = (n_mfs,) * n_in if isinstance(n_mfs, int) else tuple(n_mfs)
    if len(counts) != n_in or any(int(c) != c or c < 2 for c in counts):
        raise ConfigError(f"n_mfs must be integers >= 2, one per input ({n_in}), got {n_mfs!r}")
    if kind not in ("gbellmf", "gaussmf"):
        raise ConfigError(f"grid_sugeno builds gbellmf or gaussmf sets, got {kind!r}")
    if output not in ("linear", "constant"):
        raise ConfigError(f"output must be 'linear' or 'constant', got {output!r}")
    names = input_names or tuple(f"x{j + 1}" for j in range(n_in))
    inputs = []
    for j, n in enumerate(counts):
        lo, hi = float(X[:, j].min()), float(X[:, j].max())
        if not hi > lo:
            raise ConfigError(f"input {names[j]} is constant in the data ({lo}); it cannot be partitioned")
        step = (hi - lo) / (n - 1)
        sets = {}
        for k, c in enumerate(np.linspace(lo, hi, n)):
            p = [step / 2, 2.0, c] if kind == "gbellmf" else [step / (2 * math.sqrt(2 * math.log(2))), c]
            sets[f"mf{k + 1}"] = (kind, p)
        inputs.append((names[j], (lo, hi), sets))
    combos = list(np.ndindex(*counts))
    lo, hi = float(y.min()), float(y.max())
    hi = hi if hi > lo else lo + 1.0
    zero = [0.0] * (n_in + 1) if output == "linear" else [float(y.mean())]
    terms = {f"out{r + 1}": (output, zero) for r in range(len(combos))}
    rules = [(tuple(int(i) + 1 for i in c), (r + 1,)) for r, c in enumerate(combos)]
    return sugeno(inputs, [(output_name, (lo, hi), terms)], rules, name=name)


# -- parameters of a system --------------------------------------------------------------------
def _params(s: FuzzySystem) -> tuple[tuple[jax.Array, ...], tuple[jax.Array, ...]]:
    """(premise parameters, consequent parameters): one array per term, inputs then outputs."""
    prem = tuple(jnp.asarray(mf.params) for v in s.inputs for mf in v.terms)
    cons = tuple(jnp.asarray(mf.params) for v in s.outputs for mf in v.terms)
    return prem, cons


def _with_terms(variables: tuple[Variable, ...], flat) -> tuple[Variable, ...]:
    it = iter(flat)
    return tuple(
        dataclasses.replace(v, terms=tuple(dataclasses.replace(mf, params=next(it)) for mf in v.terms))
        for v in variables
    )


def _rebuild(s: FuzzySystem, prem, cons) -> FuzzySystem:
    return dataclasses.replace(s, inputs=_with_terms(s.inputs, prem), outputs=_with_terms(s.outputs, cons))


def _kinds(variables):
    return [(mf.kind, float(v.range[1] - v.range[0])) for v in variables for mf in v.terms]


def _project(params, kinds):
    """Membership parameters made valid again after a gradient step (see the module docstring)."""
    out = []
    for p, (kind, width) in zip(params, kinds):
        if kind in _ORDERED:
            p = jnp.sort(p)
        for i in _WIDTH.get(kind, ()):
            p = p.at[i].set(jnp.maximum(jnp.abs(p[i]), 1e-6 * width))
        out.append(p)
    return tuple(out)


def _predict(s: FuzzySystem, X):
    return jax.vmap(s._evaluate_one)(X)


@dataclasses.dataclass
class FitResult:
    """Outcome of :func:`fit`.

    Attributes
    ----------
    fis
        The system of the best epoch (smallest check RMSE, else smallest training RMSE).
    history
        One row per epoch (0 = the start system): ``epoch``, ``train_rmse``, ``check_rmse``
        (NaN without check data), ``wall_s``.
    best_epoch
        Epoch of ``fis``.
    method
        ``"hybrid"`` or ``"adam"``.
    """

    fis: FuzzySystem
    history: pd.DataFrame
    best_epoch: int
    method: str
    wall_time: float

    def plot(self, path: str | Path, *, title: str = "") -> Path:
        """Learning curves: training and check RMSE against epochs (log scale), best epoch marked."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        h = self.history
        fig, ax = plt.subplots(figsize=(6.5, 3.8))
        ax.plot(h["epoch"], h["train_rmse"], label="training")
        if h["check_rmse"].notna().any():
            ax.plot(h["epoch"], h["check_rmse"], label="checking")
        ax.axvline(self.best_epoch, color="k", lw=0.8, ls=":", label=f"kept (epoch {self.best_epoch})")
        ax.set_yscale("log")
        ax.set_xlabel("epoch")
        ax.set_ylabel("RMSE")
        ax.set_title(title or f"{self.method}: {self.fis.name}")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return Path(path)


def _as_data(X, y, fis, what):
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float)
    n_in, n_out = len(fis.inputs), len(fis.outputs)
    if X.ndim == 1 and n_in == 1:
        X = X[:, None]
    if y.ndim == 1:
        y = y[:, None]
    if X.ndim != 2 or X.shape[1] != n_in:
        raise ConfigError(f"{what} inputs must be (N, {n_in}) for {fis.name!r}, got shape {X.shape}")
    if y.shape != (X.shape[0], n_out):
        raise ConfigError(f"{what} targets must be (N, {n_out}) with N = {X.shape[0]}, got shape {y.shape}")
    if X.shape[0] < 1:
        raise ConfigError(f"{what} data is empty")
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(y))):
        raise ConfigError(f"{what} data holds non-finite values (nan/inf)")
    return jnp.asarray(X), jnp.asarray(y)


def fit(
    fis: FuzzySystem,
    X,
    y,
    *,
    X_check=None,
    y_check=None,
    method: str = "hybrid",
    epochs: int = 100,
    learning_rate: float = 0.01,
    patience: int | None = None,
    optimizer: Any = None,
) -> FitResult:
    """Fit a Mamdani or Sugeno system to data.

    Parameters
    ----------
    fis
        Start system (its structure is kept; its parameters are the first guess).
    X, y
        Training inputs ``(N, n_in)`` and targets ``(N,)`` or ``(N, n_out)``.
    X_check, y_check
        Checking data for early stopping (optional, both or neither).
    method
        ``"hybrid"`` (Sugeno: least squares for the consequents + gradient for the premises,
        Jang 1993) or ``"adam"`` (gradient for everything; Mamdani or Sugeno).
    epochs
        Passes over the training set (≥ 1).
    learning_rate
        Step size of the default optimiser (``optax.adam``).
    patience
        Stop after this many epochs without a new best check (or training) RMSE.
    optimizer
        An ``optax.GradientTransformation`` replacing Adam.

    Returns
    -------
    FitResult
    """
    import optax

    if method not in FIT_METHODS:
        raise ConfigError(f"unknown fit method {method!r}; known: {', '.join(FIT_METHODS)}")
    if method == "hybrid" and not all(mf.kind in _CONSEQUENTS for v in fis.outputs for mf in v.terms):
        raise ConfigError(
            "method 'hybrid' (ANFIS) needs Sugeno consequents (constant or linear output terms), "
            "in which the output is linear; use method 'adam' for a Mamdani system"
        )
    if int(epochs) != epochs or epochs < 1:
        raise ConfigError(f"epochs must be an integer >= 1, got {epochs!r}")
    if not (math.isfinite(learning_rate) and learning_rate > 0):
        raise ConfigError(f"learning_rate must be a finite number > 0, got {learning_rate!r}")
    if patience is not None and (int(patience) != patience or patience < 1):
        raise ConfigError(f"patience must be an integer >= 1, got {patience!r}")
    if (X_check is None) != (y_check is None):
        raise ConfigError("give both X_check and y_check, or neither")
    Xt, yt = _as_data(X, y, fis, "training")
    check = _as_data(X_check, y_check, fis, "checking") if X_check is not None else None
    opt = optimizer or optax.adam(learning_rate)
    kinds_in, kinds_out = _kinds(fis.inputs), _kinds(fis.outputs)
    hybrid = method == "hybrid"

    def mse(prem, cons, X, Y):
        return jnp.mean((_predict(_rebuild(fis, prem, cons), X) - Y) ** 2)

    @jax.jit
    def lse(prem, cons):
        # y = Φ θ exactly (Jang eq. 19): Φ is the Jacobian of the outputs in the consequents
        flat, unravel = jax.flatten_util.ravel_pytree(cons)
        phi = jax.jacfwd(lambda th: _predict(_rebuild(fis, prem, unravel(th)), Xt))(jnp.zeros_like(flat))
        return phi.reshape(-1, flat.shape[0])

    @jax.jit
    def step(trainable, other, opt_state):
        if hybrid:
            loss, g = jax.value_and_grad(lambda p: mse(p, other, Xt, yt))(trainable)
        else:
            loss, g = jax.value_and_grad(lambda pc: mse(*pc, Xt, yt))(trainable)
        updates, opt_state = opt.update(g, opt_state, trainable)
        new = optax.apply_updates(trainable, updates)
        if hybrid:
            new = _project(new, kinds_in)
        else:
            new = (_project(new[0], kinds_in), _project(new[1], kinds_out))
        return new, opt_state, loss

    rmse = jax.jit(lambda prem, cons, X, Y: jnp.sqrt(mse(prem, cons, X, Y)))

    def solve(prem, cons):
        phi = np.asarray(lse(prem, cons))
        theta, *_ = np.linalg.lstsq(phi, np.asarray(yt).reshape(-1), rcond=None)
        _, unravel = jax.flatten_util.ravel_pytree(cons)
        return unravel(jnp.asarray(theta))

    prem, cons = _params(fis)
    rows, t0 = [], time.perf_counter()
    best = (math.inf, 0, prem, cons)

    def record(epoch, prem, cons):
        nonlocal best
        tr = float(rmse(prem, cons, Xt, yt))
        ch = float(rmse(prem, cons, *check)) if check is not None else math.nan
        rows.append(dict(epoch=epoch, train_rmse=tr, check_rmse=ch, wall_s=time.perf_counter() - t0))
        score = ch if check is not None else tr
        if score < best[0]:
            best = (score, epoch, prem, cons)

    record(0, prem, cons)
    trainable = prem if hybrid else (prem, cons)
    opt_state = opt.init(trainable)
    for epoch in range(1, int(epochs) + 1):
        if hybrid:
            cons = solve(prem, cons)
            # the error after the forward pass is that of (premises of this epoch, new consequents)
            record(epoch, prem, cons)
            prem, opt_state, _ = step(prem, cons, opt_state)
        else:
            (prem, cons), opt_state, _ = step((prem, cons), None, opt_state)
            record(epoch, prem, cons)
        if not all(np.all(np.isfinite(np.asarray(p))) for p in (*prem, *cons)):
            raise ConfigError(
                f"fit diverged at epoch {epoch} (non-finite parameters); lower the learning rate (now {learning_rate})"
            )
        if patience is not None and epoch - best[1] >= patience:
            break
    _, best_epoch, bp, bc = best
    fitted = _rebuild(fis, bp, bc)
    _checked(fitted)
    return FitResult(
        fis=fitted,
        history=pd.DataFrame(rows),
        best_epoch=int(best_epoch),
        method=method,
        wall_time=time.perf_counter() - t0,
    )


def _checked(s: FuzzySystem) -> None:
    """Every fitted membership function passes the constructor's validation."""
    for v in s.inputs + s.outputs:
        for t, mf in zip(v.term_names, v.terms):
            if mf.kind not in _CONSEQUENTS:
                membership(mf.kind, np.asarray(mf.params), key=f"{v.name}.{t}")

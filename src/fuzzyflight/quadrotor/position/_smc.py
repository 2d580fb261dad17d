"""The sliding-mode law of every quadrotor channel (reference sheet ``quadrotor.md`` §2.5–2.6)::

    s = ė + λ e,   u = a_ref + λ ė + k σ(s/Φ) + η s   ⇒   ṡ = −k σ(s/Φ) − η s,  V = s²/2,  V̇ ≤ 0

with the error ``e = reference − measured``, the feed-forward acceleration ``a_ref`` and the
switching function ``σ``: :func:`sat` (boundary layer Φ) or :func:`sign` (the discontinuous law).
The outer x/y loop and the inner altitude and attitude channels all call :func:`sliding_mode`.
"""

from __future__ import annotations

import jax.numpy as jnp


def sat(x):
    """Boundary-layer saturation sat(x) = clip(x, −1, 1)."""
    return jnp.clip(x, -1.0, 1.0)


def sign(x):
    """The discontinuous switching function sign(x) (true sliding mode; chatters at the control rate)."""
    return jnp.sign(x)


def sliding_mode(e, de, acc_ref, lam, k, eta, phi, switch=sat):
    """Desired acceleration ``u = a_ref + λė + k σ(s/Φ) + η s`` and the sliding variable ``s = ė + λe``.

    Parameters
    ----------
    e, de
        Error ``reference − measured`` and its rate (scalars or arrays of one unit per channel).
    acc_ref
        Feed-forward acceleration ``a_ref`` (the reference's second derivative, plus g for altitude).
    lam, k, eta, phi
        Surface slope λ [1/s], switching gain k, linear reaching gain η [1/s], boundary layer Φ.
    switch
        Switching function σ of ``s/Φ`` (:func:`sat` or :func:`sign`).

    Returns
    -------
    (u, s)
    """
    s = de + lam * e
    return acc_ref + lam * de + k * switch(s / phi) + eta * s, s

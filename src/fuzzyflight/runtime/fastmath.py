"""Elementary functions that XLA:CPU vectorises.

XLA:CPU evaluates float64 ``sin`` and ``cos`` by a scalar libm call per element, so in a batched
simulation (``vmap`` over hundreds of vehicles) they cannot use the CPU's vector units.
:func:`sincos` is written in plain arithmetic, which XLA fuses into one vectorised kernel
(measured in docs/performance.md). Where the argument is computed in a kernel of its own (see
:func:`fuzzyflight.runtime.devices.computed_once`) the gain is largest; fused into a larger kernel, the
same polynomial may not vectorise (an ``asin`` written the same way gained nothing there).
"""

from __future__ import annotations

import math
from decimal import Decimal, localcontext
from fractions import Fraction

import jax
import jax.numpy as jnp

__all__ = ["sincos"]

#: π/2 to 50 digits (the only constant the reduction needs).
_HALF_PI = "1.5707963267948966192313216916397514420985846996876"


def _cody_waite(n_parts: int = 3, bits: int = 33) -> tuple[float, ...]:
    """π/2 as a sum of ``n_parts`` doubles, all but the last with ``bits`` significant bits, so that
    ``k·P_i`` is exact for integers ``|k| < 2^(53 − bits)`` (Cody & Waite, *Software Manual for
    the Elementary Functions*, 1980, ch. 8)."""
    with localcontext() as ctx:
        ctx.prec = 60
        rest = Fraction(Decimal(_HALF_PI))
    parts = []
    for _ in range(n_parts - 1):
        m, e = math.frexp(float(rest))
        p = math.ldexp(math.floor(m * 2.0**bits) / 2.0**bits, e)
        parts.append(p)
        rest -= Fraction(p)
    parts.append(float(rest))
    return tuple(parts)


_P1, _P2, _P3 = _cody_waite()
#: Taylor coefficients of sin r (r³ … r¹⁵) and cos r (r⁴ … r¹⁶): on |r| ≤ π/4 the first omitted
#: terms are 4.6e-17 and 2.0e-18, below half an ulp of the result.
_SIN = tuple((-1) ** k / math.factorial(2 * k + 1) for k in range(1, 8))
_COS = tuple((-1) ** k / math.factorial(2 * k) for k in range(2, 9))


def _horner(z, coefficients):
    acc = coefficients[-1]
    for c in coefficients[-2::-1]:
        acc = acc * z + c
    return acc


@jax.custom_jvp
def sincos(x):
    """``(sin x, cos x)`` of a float64 array, elementwise, within 2 ulp of libm for ``|x| ≤ 1e5``.

    Argument reduction ``x = k·π/2 + r``, ``|r| ≤ π/4``, with π/2 in three Cody–Waite parts
    (``k·P1`` and ``k·P2`` exact for ``|k| < 2^20``, i.e. ``|x| <`` 1.6e6; beyond it the error
    grows with ``|x|``), then the sine and cosine series of ``r`` and the quadrant ``k mod 4``. NaN and
    ±∞ give NaN. The derivative is exact: ``d(sin, cos) = (cos, −sin)·dx``.
    """
    x = jnp.asarray(x, jnp.float64)
    k = jnp.round(x * (2.0 / math.pi))
    r = ((x - k * _P1) - k * _P2) - k * _P3
    z = r * r
    s = r + r * z * _horner(z, _SIN)
    c = (1.0 - 0.5 * z) + z * z * _horner(z, _COS)
    q = k - 4.0 * jnp.floor(0.25 * k)  # k mod 4 in {0, 1, 2, 3}
    sin = jnp.where(q == 0, s, jnp.where(q == 1, c, jnp.where(q == 2, -s, -c)))
    cos = jnp.where(q == 0, c, jnp.where(q == 1, -s, jnp.where(q == 2, -c, s)))
    return sin, cos


@sincos.defjvp
def _sincos_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    s, c = sincos(x)
    return (s, c), (c * dx, -s * dx)

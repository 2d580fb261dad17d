"""``fuzzyflight reproduce``: run every experiment of the seed papers and write one report per
seed and an index (see :func:`reproduce`).

>>> from fuzzyflight.reproduce import reproduce
>>> reproduce("seed002", "results/reproduce", quick=True)   # OUT/index.html, OUT/seed002/report.html
"""

from __future__ import annotations

from fuzzyflight.core.lazy import lazy_namespace as _lazy_namespace

#: public name -> (module, attribute)
_LAZY = {
    "SEEDS": ("._reproduce", "SEEDS"),
    "Seed": ("._reproduce", "Seed"),
    "reproduce": ("._reproduce", "reproduce"),
    "seed_plan": ("._reproduce", "seed_plan"),
    "with_differences": ("._reproduce", "with_differences"),
}

__all__ = list(_LAZY)


__getattr__, __dir__ = _lazy_namespace(__name__, _LAZY, globals())

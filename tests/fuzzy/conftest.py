import numpy as np
import pytest
import skfuzzy

import fuzzyflight  # noqa: F401  (enables x64)
from fuzzyflight import fuzzy as fz

QUALITY = {"poor": ("trimf", [0, 0, 5]), "average": ("trimf", [0, 5, 10]), "good": ("trimf", [5, 10, 10])}
TIP = {"low": ("trimf", [0, 0, 13]), "medium": ("trimf", [0, 13, 25]), "high": ("trimf", [13, 25, 25])}
TIP_RULES = [
    "if quality is poor or service is poor then tip is low",
    "if service is average then tip is medium",
    "if service is good or quality is good then tip is high",
]


def tipping(**kw):
    return fz.mamdani(
        [("quality", (0, 10), QUALITY), ("service", (0, 10), QUALITY)],
        [("tip", (0, 25), TIP)],
        TIP_RULES,
        name="tipping",
        **kw,
    )


def sk_mf(kind, p, x):
    """Membership function ``kind`` with our (MATLAB) parameters ``p``, sampled by scikit-fuzzy in NumPy.

    Independent of our implementation (test_membership checks that the two agree) and free of the
    per-shape JAX dispatch/compilation that sampling our MFs eagerly on many universes costs.
    """
    args = [p[i] for i in fz.SKFUZZY_ORDER[kind]]
    x = np.asarray(x, dtype=float)
    return (
        getattr(skfuzzy, kind)(x, np.asarray(args)) if kind in ("trimf", "trapmf") else getattr(skfuzzy, kind)(x, *args)
    )


@pytest.fixture
def rng():
    return np.random.default_rng(1234)

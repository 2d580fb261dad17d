import numpy as np
import pytest

import fuzzyflight  # noqa: F401  (enables x64)
from fuzzyflight import fuzzy as fz

QUALITY = {"poor": ("trimf", [0, 0, 5]), "average": ("trimf", [0, 5, 10]), "good": ("trimf", [5, 10, 10])}
TIP = {"low": ("trimf", [0, 0, 13]), "medium": ("trimf", [0, 13, 25]), "high": ("trimf", [13, 25, 25])}
TIP_RULES = ["if quality is poor or service is poor then tip is low",
             "if service is average then tip is medium",
             "if service is good or quality is good then tip is high"]


def tipping(**kw):
    return fz.mamdani([("quality", (0, 10), QUALITY), ("service", (0, 10), QUALITY)], [("tip", (0, 25), TIP)],
                      TIP_RULES, name="tipping", **kw)


@pytest.fixture
def tip_system():
    return tipping


@pytest.fixture
def rng():
    return np.random.default_rng(1234)

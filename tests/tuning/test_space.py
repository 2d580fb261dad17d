"""Search space: flattening, scaling, bounds, and the bounds file's errors."""

from __future__ import annotations

import functools
import math
import tomllib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fuzzyflight.core.errors import ConfigError
from fuzzyflight.scenarios import from_dict
from fuzzyflight.tuning import SearchSpace

from .conftest import PD_TOML


def test_declared_tunable_gains_and_scales(pd_scenario):
    sp = SearchSpace.from_controller(pd_scenario.controller("pd"))
    assert sp.names == ["kp", "kd", "u0"]
    assert [d.scale for d in sp.dims] == ["log", "log", "linear"]
    assert (sp.lower.tolist(), sp.upper.tolist()) == ([0.1, 0.01, -5.0], [1000.0, 100.0, 5.0])
    # log scale: the unit-box midpoint is the geometric mean of the bounds
    x = sp.to_physical(np.array([0.5, 0.5, 0.5]))
    assert x[0] == pytest.approx(math.sqrt(0.1 * 1000.0)) and x[1] == pytest.approx(1.0) and x[2] == pytest.approx(0.0)
    # the start point is the scenario's configuration
    np.testing.assert_allclose(sp.to_physical(sp.initial()), [0.2, 0.02, 0.0], rtol=1e-12)


def test_array_gain_made_tunable_by_bounds_and_flattened(sf_scenario):
    ctrl = sf_scenario.controller("state-feedback")
    with pytest.raises(ConfigError, match="nothing to tune"):
        SearchSpace.from_controller(ctrl)
    sp = SearchSpace.from_controller(
        ctrl, {"bounds": {"K": [0.0, 50.0], "K[0,1]": {"lo": 0.1, "hi": 10.0, "scale": "log"}}}
    )
    assert sp.names == ["K[0,0]", "K[0,1]"]
    assert [d.scale for d in sp.dims] == ["linear", "log"]
    g = sp.gains(np.array([0.5, 1.0]))
    assert g == {"K": [[25.0, 10.0]]}
    assert np.asarray(sp.apply(np.array([0.5, 1.0])).K).tolist() == [[25.0, 10.0]]


@functools.lru_cache(maxsize=1)
def _pd_space():
    sc = from_dict(tomllib.loads(PD_TOML))
    return SearchSpace.from_controller(sc.controller("pd"))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=3, max_size=3))
def test_decoded_gains_never_leave_the_bounds(u):
    sp = _pd_space()
    x = sp.to_physical(np.array(u))
    assert np.all(x >= sp.lower) and np.all(x <= sp.upper)
    # unit -> physical -> unit is the identity inside the box
    uc = np.clip(np.array(u), 0, 1)
    np.testing.assert_allclose(sp.to_unit(sp.to_physical(uc)), uc, atol=1e-12)


@pytest.mark.parametrize(
    "content, match",
    [
        ("[bounds]\nkq = [0.1, 1.0]\n", "unknown parameter 'kq'"),
        ("[bounds]\nkp = [5.0, 1.0]\n", "lo < hi"),
        ("[bounds]\nkp = [1.0, 1.0]\n", "lo < hi"),
        ('[bounds]\nkp = { lo = 0.0, hi = 1.0, scale = "log" }\n', "log scale needs lo > 0"),
        ('[bounds]\nkp = { lo = 1.0, hi = 2.0, scale = "cubic" }\n', "scale must be"),
        ("[bounds]\nkp = [1.0]\n", "expected \\[lo, hi\\]"),
        ("[bounds]\nkp = [-1.0, 2.0]\n", "admissible range"),
        ('[bounds]\nkp = ["a", 2.0]\n', "finite numbers"),
        ('only = ["kp", "kz"]\n', "unknown parameter 'kz'"),
        ("limits = 3\n", "unknown key"),
        ("[bounds]\nkp = [0.1, 2.0\n", "not valid TOML"),
    ],
)
def test_malformed_bounds_file_is_a_clear_error(pd_scenario, tmp_path, content, match):
    f = tmp_path / "bounds.toml"
    f.write_text(content)
    with pytest.raises(ConfigError, match=match) as e:
        SearchSpace.from_controller(pd_scenario.controller("pd"), f)
    assert str(f) in str(e.value)


def test_only_and_exclude(pd_scenario):
    c = pd_scenario.controller("pd")
    assert SearchSpace.from_controller(c, {"only": ["kd"]}).names == ["kd"]
    assert SearchSpace.from_controller(c, {"exclude": ["u0"]}).names == ["kp", "kd"]


def test_element_outside_the_array_shape(sf_scenario):
    with pytest.raises(ConfigError, match="not an element"):
        SearchSpace.from_controller(sf_scenario.controller("state-feedback"), {"bounds": {"K[0,2]": [0.0, 1.0]}})

"""The plugin registry: discovery through entry points, no import side effects, clear errors."""

from __future__ import annotations

import importlib.metadata as md
import subprocess
import sys

import pytest

from fuzzyflight.core import registry
from fuzzyflight.core.errors import ConfigError


def _fresh(code: str) -> list[str]:
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr
    return p.stdout.split()


def test_import_fuzzyflight_imports_no_matplotlib_and_no_vehicle():
    probe = (
        "import sys; {}; print(int('matplotlib' in sys.modules), "
        "int(any(m.startswith('fuzzyflight.quadrotor') for m in sys.modules)))"
    )
    assert _fresh(probe.format("import fuzzyflight")) == ["0", "0"]
    # asking for a controller loads the vehicle plugin, still without matplotlib ...
    assert _fresh(probe.format("from fuzzyflight.core import registry; registry.controller('afflc')")) == ["0", "1"]
    # ... nor does the plant's figure hook: its figures import matplotlib when they are drawn
    assert _fresh(probe.format("from fuzzyflight.core import registry; registry.figure_hook('quadrotor-6dof')")) == [
        "0",
        "1",
    ]


def test_in_tree_vehicles_are_declared_as_entry_points():
    eps = {e.name: e.value for e in md.entry_points(group=registry.ENTRY_POINT_GROUP)}
    assert eps.get("quadrotor-position") == "fuzzyflight.quadrotor.position:register"
    from fuzzyflight.quadrotor.position import SMC, Quadrotor6DOF

    assert registry.controller("smc") is SMC and registry.plant("quadrotor-6dof") is Quadrotor6DOF
    assert "quadrotor-payload" in registry.scenario_names() and "afflc_gamma" in registry.fuzzy_system_names()


def test_a_name_registered_by_two_plugins_is_an_error():
    from fuzzyflight.validation import PD

    reg = registry.Registry()
    reg.run_plugin(lambda r: r.controller(PD), "plugin 'a'")
    reg.run_plugin(lambda r: r.controller(PD), "plugin 'a'")  # the same plugin again: harmless
    with pytest.raises(ConfigError, match=r"controller 'pd' registered twice \(by plugin 'a' and by plugin 'b'\)"):
        reg.run_plugin(lambda r: r.controller(type("PD2", (PD,), {})), "plugin 'b'")


def test_load_plugin_errors_name_the_plugin(tmp_path):
    with pytest.raises(ConfigError, match="plugin file not found"):
        registry.load_plugin(str(tmp_path / "missing.py"))
    (tmp_path / "broken.py").write_text("def register(reg:\n")
    with pytest.raises(ConfigError, match=r"plugin '.*broken.py' failed to import: SyntaxError"):
        registry.load_plugin(str(tmp_path / "broken.py"))
    assert str(tmp_path / "broken.py") not in registry.loaded_plugins()


def test_a_run_of_one_vehicle_imports_no_other():
    """The attitude and hypersonic plugins register their plant and controllers by name: a
    position run does not import them; looking one up does."""
    probe = (
        "import sys; from fuzzyflight.core import registry; registry.controller('afflc'); "
        "print(*(int(any(m.startswith(p) for m in sys.modules)) for p in "
        "('fuzzyflight.quadrotor.attitude._', 'fuzzyflight.hypersonic._'))); "
        "registry.controller('do-afsmpc'); registry.plant('fahv'); "
        "print(*(int(any(m.startswith(p) for m in sys.modules)) for p in "
        "('fuzzyflight.quadrotor.attitude._', 'fuzzyflight.hypersonic._')))"
    )
    assert _fresh(probe) == ["0", "0", "1", "1"]


def test_a_class_registered_by_name_is_checked_when_looked_up(tmp_path, monkeypatch):
    (tmp_path / "lazy_vehicle.py").write_text(
        "from fuzzyflight.validation import PD\n"
        "class Lazy(PD):\n    name = 'lazy-pd'\n"
        "class Misnamed(PD):\n    name = 'other'\n"
        "class NotAController:\n    name = 'nope'\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = registry.Registry()
    reg.run_plugin(
        lambda r: (
            r.controller("lazy_vehicle:Lazy", name="lazy-pd"),
            r.controller("lazy_vehicle:Misnamed", name="misnamed"),
            r.controller("lazy_vehicle:NotAController", name="nope"),
            r.controller("no_such_module_xyz:C", name="ghost"),
        ),
        "plugin 'lazy'",
    )
    assert "lazy_vehicle" not in sys.modules  # nothing imported at registration
    cls = reg._resolved(reg._controllers, "controller", "lazy-pd")
    assert cls.__name__ == "Lazy" and reg._controllers["lazy-pd"] is cls
    with pytest.raises(
        ConfigError,
        match=r"plugin 'lazy' registers lazy_vehicle:Misnamed as controller 'misnamed', "
        r"but its name is 'other'",
    ):
        reg._resolved(reg._controllers, "controller", "misnamed")
    with pytest.raises(ConfigError, match=r"plugin 'lazy' registers .*NotAController.* expected a subclass"):
        reg._resolved(reg._controllers, "controller", "nope")
    with pytest.raises(
        ConfigError,
        match=r"plugin 'lazy': controller 'ghost' \(no_such_module_xyz:C\) failed to "
        r"import: ModuleNotFoundError",
    ):
        reg._resolved(reg._controllers, "controller", "ghost")
    with pytest.raises(ConfigError, match=r"give \"module:Class\" and its name="):
        reg.run_plugin(lambda r: r.plant("lazy_vehicle:Lazy"), "plugin 'lazy'")

"""One registry of plants, controllers, references, metric kinds, scenarios, figures and tables.

Nothing is registered as an import side effect. Entries come from *plugins*: a plugin is a
callable ``register(reg: Registry) -> None`` that fills the registry it is given. Plugins are
found, on the first lookup, from

1. the entry-point group ``fuzzyflight.plugins`` (the in-tree vehicles are declared there in
   ``pyproject.toml``, exactly as a user's installed package would be);
2. the environment variable ``FUZZYFLIGHT_PLUGINS`` (module names or ``.py`` paths, separated
   by ``,`` or the OS path separator; module names are looked up on ``sys.path`` and, last, in the
   current directory);
3. :func:`load_plugin` (what ``fuzzyflight --plugin MODULE`` calls).

A plugin module names its hook ``register``::

    def register(reg):
        reg.plant(MyPlant)
        reg.controller(MyController)
        reg.scenarios(importlib.resources.files(__name__) / "scenarios")
        reg.figures("my-plant", "my_package._figures:figures")   # imported only when drawing

Figure, table and experiment hooks may be given as ``"module:function"`` strings so that their
module (and matplotlib) is imported only when a report is drawn or the experiment is run.
Plants and controllers may be given as ``"module:Class"`` with their name
(``reg.controller("my_package._ctrl:MyController", name="my-ctrl")``): the module is imported,
and the class checked, when the name is first looked up, so a run that uses other vehicles does
not import this one. A plugin
may also ship tuned gains for a plant (``reg.tuned_gains("my-plant", "my_package:tuned.toml")``,
what ``fuzzyflight run --tuned`` uses) and named experiments
(``reg.experiment("my-sweep", "my_package._exp:sweep", "what it shows")``, what
``fuzzyflight experiment run`` runs).
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.metadata as _md
import importlib.util
import os
import sys
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from .errors import ConfigError, UnknownNameError

__all__ = [
    "Registry",
    "ENTRY_POINT_GROUP",
    "ENV_VAR",
    "load_plugin",
    "get",
    "plant",
    "controller",
    "reference",
    "metric_kind",
    "plants",
    "controllers",
    "references",
    "metric_kinds",
    "scenario_names",
    "scenario_file",
    "fuzzy_system_names",
    "fuzzy_system_file",
    "figure_hook",
    "table_hook",
    "loaded_plugins",
    "tuned_gains_file",
    "experiments",
    "experiment_hook",
]

ENTRY_POINT_GROUP = "fuzzyflight.plugins"
ENV_VAR = "FUZZYFLIGHT_PLUGINS"

Hook = Callable[..., Any] | str


#: The base class of each kind of entry a plugin may register as ``"module:Class"``.
_BASES = {"plant": "fuzzyflight.core.plant.Plant", "controller": "fuzzyflight.core.controller.Controller"}


@dataclasses.dataclass(frozen=True)
class _Deferred:
    """A plant or controller registered as ``"module:Class"``: imported and checked on first use."""

    target: str
    origin: str


def _resolve_hook(hook: Hook) -> Callable[..., Any]:
    if callable(hook):
        return hook
    mod, _, attr = hook.partition(":")
    return getattr(importlib.import_module(mod), attr)


@dataclasses.dataclass
class Registry:
    """The tables a plugin's ``register(reg)`` fills. Each method returns its argument, so it can
    be used as a decorator (``@reg.controller``)."""

    _plants: dict[str, type] = dataclasses.field(default_factory=dict)
    _controllers: dict[str, type] = dataclasses.field(default_factory=dict)
    _references: dict[str, type] = dataclasses.field(default_factory=dict)
    _metrics: dict[str, Any] = dataclasses.field(default_factory=dict)
    _scenarios: dict[str, Any] = dataclasses.field(default_factory=dict)  # name -> Traversable/Path
    _figures: dict[str, list[Hook]] = dataclasses.field(default_factory=dict)
    _tables: dict[str, list[Hook]] = dataclasses.field(default_factory=dict)
    _fuzzy_systems: dict[str, Any] = dataclasses.field(default_factory=dict)  # name -> .fis/.toml file
    _tuned_gains: dict[str, Any] = dataclasses.field(default_factory=dict)  # plant -> gains file
    _experiments: dict[str, tuple[Hook, str]] = dataclasses.field(default_factory=dict)  # name -> (hook, doc)
    _origin: dict[tuple[str, str], str] = dataclasses.field(default_factory=dict)
    _current: str = "<user>"

    # -- what plugins call ---------------------------------------------------------
    def _put(self, table: dict, what: str, name: str, value: Any) -> None:
        prev = self._origin.get((what, name))
        if name in table and table[name] is not value and prev != self._current:
            raise ConfigError(f"{what} {name!r} registered twice (by {prev} and by {self._current})")
        table[name] = value
        self._origin[(what, name)] = self._current

    def _check(self, cls: Any, base: str, what: str, attr: str) -> None:
        mod, _, name = base.rpartition(".")
        base_cls = getattr(importlib.import_module(mod), name)
        if not (isinstance(cls, type) and issubclass(cls, base_cls)):
            raise ConfigError(f"{self._current} registers {cls!r} as a {what}; expected a subclass of {base}")
        if not isinstance(getattr(cls, attr, None), str):
            raise ConfigError(f"{self._current} registers {what} {cls.__name__} without a class-level {attr!r} string")

    def plant(self, cls: type | str, name: str | None = None) -> type | str:
        """Register a :class:`~fuzzyflight.core.plant.Plant` subclass under ``cls.name``, or
        ``"module:Class"`` under ``name`` (imported when first looked up)."""
        return self._class(self._plants, "plant", cls, name)

    def controller(self, cls: type | str, name: str | None = None) -> type | str:
        """Register a :class:`~fuzzyflight.core.controller.Controller` subclass under ``cls.name``, or
        ``"module:Class"`` under ``name`` (imported when first looked up)."""
        return self._class(self._controllers, "controller", cls, name)

    def _class(self, table: dict, what: str, cls: Any, name: str | None) -> Any:
        if isinstance(cls, str):
            mod, colon, attr = cls.partition(":")
            if not (mod and colon and attr) or not isinstance(name, str) or not name:
                raise ConfigError(f'{self._current} registers {what} {cls!r}: give "module:Class" and its name=')
            self._put(table, what, name, _Deferred(cls, self._current))
            return cls
        self._check(cls, _BASES[what], what, "name")
        if name is not None and name != cls.name:
            raise ConfigError(
                f"{self._current} registers {what} {cls.__name__} as {name!r}, but its name is {cls.name!r}"
            )
        self._put(table, what, cls.name, cls)
        return cls

    def _resolved(self, table: dict, what: str, name: str) -> Any:
        """``table[name]``; a deferred class (plants, controllers) imported and checked now, then kept."""
        entry = table[name]
        if not isinstance(entry, _Deferred):
            return entry
        prev, self._current = self._current, entry.origin
        try:
            try:
                cls: Any = _resolve_hook(entry.target)
            except Exception as e:
                raise ConfigError(
                    f"{entry.origin}: {what} {name!r} ({entry.target}) failed to import: {type(e).__name__}: {e}"
                ) from None
            self._check(cls, _BASES[what], what, "name")
            if cls.name != name:
                raise ConfigError(
                    f"{entry.origin} registers {entry.target} as {what} {name!r}, but its name is {cls.name!r}"
                )
        finally:
            self._current = prev
        table[name] = cls
        return cls

    def reference(self, cls: Any) -> Any:
        """Register a :class:`~fuzzyflight.core.reference.Reference` subclass under ``cls.kind``."""
        self._check(cls, "fuzzyflight.core.reference.Reference", "reference", "kind")
        self._put(self._references, "reference kind", cls.kind, cls)
        return cls

    def metric(self, kind: Any) -> Any:
        """Register a metric kind (an object with a ``kind`` name; see :mod:`fuzzyflight.core.metrics`)."""
        self._put(self._metrics, "metric kind", kind.kind, kind)
        return kind

    def scenarios(self, folder: Any) -> None:
        """Register every ``*.toml`` file of ``folder`` (a path or an ``importlib.resources``
        traversable) as a named scenario (the file name without ``.toml``)."""
        for p in sorted(folder.iterdir(), key=lambda p: p.name):
            if p.name.endswith(".toml"):
                self._put(self._scenarios, "scenario", p.name[:-5], p)

    def scenario(self, name: str, path: Any) -> None:
        """Register one scenario file under ``name``."""
        self._put(self._scenarios, "scenario", name, path)

    def fuzzy_systems(self, folder: Any) -> None:
        """Register every ``*.fis`` / ``*.toml`` file of ``folder`` as a named fuzzy system (loadable
        by name with ``fuzzyflight fis show NAME``)."""
        for p in sorted(folder.iterdir(), key=lambda p: p.name):
            stem, dot, ext = p.name.rpartition(".")
            if dot and ext in ("fis", "toml"):
                self._put(self._fuzzy_systems, "fuzzy system", stem, p)

    def figures(self, plant_name: str, hook: Hook) -> None:
        """Register report figures for a plant: ``fn(result) -> {name: Figure}`` or ``"module:fn"``."""
        self._figures.setdefault(plant_name, []).append(hook)

    def tables(self, plant_name: str, hook: Hook) -> None:
        """Register result tables for a plant: ``fn(result) -> {title: DataFrame}`` or ``"module:fn"``."""
        self._tables.setdefault(plant_name, []).append(hook)

    def tuned_gains(self, plant_name: str, where: Any) -> None:
        """Register the shipped tuned-gains file of a plant (what ``fuzzyflight run --tuned`` uses): a
        ``[controller.NAME]`` TOML given as a path, an ``importlib.resources`` traversable or
        ``"package:resource"`` (resolved when used)."""
        self._put(self._tuned_gains, "tuned gains for plant", plant_name, where)

    def experiment(self, name: str, hook: Hook, description: str) -> None:
        """Register a named experiment (``fuzzyflight experiment run NAME``): ``hook`` is
        ``fn(**options) -> fuzzyflight.experiments.ExperimentReport`` or ``"module:fn"``; its
        keyword-only parameters are the experiment's options."""
        self._put(self._experiments, "experiment", name, (hook, description))

    # -- plugin loading ---------------------------------------------------------------
    def run_plugin(self, register: Callable[["Registry"], None], origin: str) -> None:
        """Run one plugin hook; its entries are attributed to ``origin`` (in duplicate-name errors)."""
        prev, self._current = self._current, origin
        try:
            register(self)
        except ConfigError:
            raise
        except Exception as e:
            raise ConfigError(f"{origin}: register(reg) failed: {type(e).__name__}: {e}") from None
        finally:
            self._current = prev


_REGISTRY = Registry()
_discovered = False
_loaded_plugins: list[str] = []


def _import_plugin(spec: str) -> Callable[[Registry], None]:
    """``module``, ``module:function`` or a path to a ``.py`` file -> its register hook.

    Every failure (no such module or file, an error while importing it, no callable hook) is a
    :class:`ConfigError` that names the plugin.
    """
    target, _, attr = spec.partition(":") if not spec.endswith(".py") else (spec, "", "")
    attr = attr or "register"
    try:
        if target.endswith(".py"):
            path = Path(target)
            if not path.is_file():
                raise ConfigError("plugin file not found", source=target)
            name = f"_fuzzyflight_plugin_{path.stem}"
            sp = importlib.util.spec_from_file_location(name, path)
            mod = importlib.util.module_from_spec(sp)  # type: ignore[arg-type]
            sys.modules[name] = mod
            try:
                sp.loader.exec_module(mod)  # type: ignore[union-attr]
            except BaseException:
                del sys.modules[name]
                raise
        else:
            if os.getcwd() not in sys.path and "" not in sys.path:
                sys.path.append(os.getcwd())  # as `python -m` would: a module next to the user is found
            mod = importlib.import_module(target)
    except ConfigError:
        raise
    except ModuleNotFoundError as e:
        if e.name and (target == e.name or target.startswith(e.name + ".")):
            raise ConfigError(
                f"cannot import plugin module {target!r}: no module named {e.name!r}; is it on PYTHONPATH or installed?"
            ) from None
        raise ConfigError(
            f"plugin {target!r} failed to import: it needs module {e.name!r}, which is not installed"
        ) from None
    except Exception as e:  # a plugin's own bug: say where, in one line
        raise ConfigError(f"plugin {target!r} failed to import: {type(e).__name__}: {e}") from None
    fn = getattr(mod, attr, None)
    if not callable(fn):
        raise ConfigError(
            f"plugin {target!r} has no callable {attr!r}; a plugin module defines `def register(reg): ...`"
        )
    return fn


def _discover() -> None:
    global _discovered
    if _discovered:
        return
    _discovered = True
    from . import plugin as _core_plugin

    _REGISTRY.run_plugin(_core_plugin.register, "fuzzyflight (core)")
    for ep in sorted(_md.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        origin = f"entry point {ep.name!r} ({ep.value})"
        try:
            hook = ep.load()
        except Exception as e:
            raise ConfigError(f"{origin} failed to import: {type(e).__name__}: {e}") from None
        _REGISTRY.run_plugin(hook, origin)
    for spec in _env_plugins():
        try:
            load_plugin(spec)
        except ConfigError as e:
            raise ConfigError(f"{e} (from {ENV_VAR}={os.environ.get(ENV_VAR, '')!r})") from None


def _env_plugins() -> list[str]:
    raw = os.environ.get(ENV_VAR, "")
    parts: list[str] = []
    for chunk in raw.split(","):
        parts += [p.strip() for p in chunk.split(os.pathsep) if p.strip()]
    return parts


def load_plugin(spec: str | Callable[[Registry], None]) -> None:
    """Load a plugin: a module name, ``module:function``, a ``.py`` path or a ``register`` callable.

    Loading the same plugin twice is a no-op.
    """
    _discover()
    key = spec if isinstance(spec, str) else f"{spec.__module__}.{spec.__qualname__}"
    if key in _loaded_plugins:
        return
    fn = _import_plugin(spec) if isinstance(spec, str) else spec
    _REGISTRY.run_plugin(fn, f"plugin {key!r}")
    _loaded_plugins.append(key)


def get() -> Registry:
    """The registry, with every plugin loaded."""
    _discover()
    return _REGISTRY


# -- lookups ---------------------------------------------------------------------------
def _lookup(table: str, what: str, name: str, **kw: str | None) -> Any:
    reg = get()
    entries = getattr(reg, table)
    if name not in entries:
        raise UnknownNameError(what, name, list(entries), **kw)
    return reg._resolved(entries, what, name)


def plant(name: str, **kw: str | None) -> type:
    return _lookup("_plants", "plant", name, **kw)


def controller(name: str, **kw: str | None) -> type:
    return _lookup("_controllers", "controller", name, **kw)


def reference(kind: str, **kw: str | None) -> type:
    return _lookup("_references", "reference kind", kind, **kw)


def metric_kind(kind: str, **kw: str | None) -> Any:
    return _lookup("_metrics", "metric kind", kind, **kw)


def scenario_file(name: str, **kw: str | None) -> Any:
    return _lookup("_scenarios", "scenario", name, **kw)


def fuzzy_system_file(name: str, **kw: str | None) -> Any:
    return _lookup("_fuzzy_systems", "fuzzy system", name, **kw)


def fuzzy_system_names() -> list[str]:
    return sorted(get()._fuzzy_systems)


def plants() -> dict[str, type]:
    reg = get()
    return {n: reg._resolved(reg._plants, "plant", n) for n in list(reg._plants)}


def controllers() -> dict[str, type]:
    reg = get()
    return {n: reg._resolved(reg._controllers, "controller", n) for n in list(reg._controllers)}


def references() -> dict[str, type]:
    return dict(get()._references)


def metric_kinds() -> dict[str, Any]:
    return dict(get()._metrics)


def scenario_names() -> list[str]:
    return sorted(get()._scenarios)


def figure_hook(plant_name: str) -> list[Callable[..., Any]]:
    """The figure hooks of a plant, imported now (this is where matplotlib gets imported)."""
    return [_resolve_hook(h) for h in get()._figures.get(plant_name, [])]


def table_hook(plant_name: str) -> list[Callable[..., Any]]:
    return [_resolve_hook(h) for h in get()._tables.get(plant_name, [])]


def tuned_gains_file(plant_name: str) -> Path:
    """The tuned-gains file registered for a plant; :class:`ConfigError` when none is."""
    table = get()._tuned_gains
    if plant_name not in table:
        have = ", ".join(sorted(table)) or "none"
        raise ConfigError(
            f"no tuned gains are registered for plant {plant_name!r} (plants with tuned gains: "
            f"{have}); give a gains file with --gains FILE instead"
        )
    where = table[plant_name]
    if isinstance(where, str) and ":" in where and not Path(where).is_file():
        pkg, _, res = where.partition(":")
        from importlib import resources

        where = resources.files(pkg) / res
    path = Path(str(where))
    if not path.is_file():
        raise ConfigError(f"the tuned gains registered for plant {plant_name!r} ({where}) are not a file")
    return path


def experiments() -> dict[str, str]:
    """Registered experiments: ``{name: description}``."""
    return {n: doc for n, (_, doc) in sorted(get()._experiments.items())}


def experiment_hook(name: str) -> Callable[..., Any]:
    """The function of a registered experiment, imported now."""
    return _resolve_hook(_lookup("_experiments", "experiment", name)[0])


def loaded_plugins() -> Iterable[str]:
    """Plugins loaded by :func:`load_plugin` (module names or paths), in order."""
    return tuple(_loaded_plugins)

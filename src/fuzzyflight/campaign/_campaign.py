"""A validated campaign: scenarios × controllers × design, and the inputs of each chunk of runs.

Run indices. Cases are (scenario, controller) pairs in the order of the spec; within a case, run
``i`` is grid point ``i // R`` and replicate ``i % R``; the global run index is
``case · (G·R) + i``.

Parameter paths (validated in :meth:`Campaign.build`):

``plant.<param>[idx]``
    The simulated (true) plant only: model mismatch. Controllers are still built from the
    nominal plant. Base value (for ``rel``): the scenario's true plant.
``controller.<name>.<gain>[idx]``
    A gain of controller ``<name>`` (applied to that controller's runs only; ``NaN`` in the
    other runs' rows). Base value: the scenario's configured gain.
``scenario.noise.<output>``
    Measurement-noise standard deviation (declared range [0, ∞)).
``scenario.initial_state.<state>``
    Initial state component (range: the scenario's ``[bounds]`` for that state, if any).
``scenario.events.<i>.t``
    The time [s] of the ``i``-th ``[[events]]`` entry, within ``[0, duration]``; events are
    applied in the order of their nominal times whatever the sampled times.
``scenario.events.<i>.value``
    The value of the ``i``-th ``[[events]]`` entry (e.g. the payload mass added); for a ``set``
    event the range is the parameter's declared range.
``scenario.disturbances.<i>.<field>``
    A numeric field the ``i``-th ``[[disturbances]]`` entry sets: ``value``, ``amplitude`` or
    ``slope`` (unit of its channel), ``frequency`` [Hz, ≥ 0], ``phase`` [rad], ``t0``/``t1`` [s].
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..core import registry
from ..core import tomlio as _toml
from ..core.errors import ConfigError
from ..core.signals import names
from ..scenarios import Scenario, disturbance_channels, from_dict, load
from ._sampling import Design, Distribution, make_distribution
from ._spec import CampaignSpec, load_spec, spec_from_dict, split_element, unknown_path

if TYPE_CHECKING:
    from ..core.sim import Batch

__all__ = ["Campaign", "Target", "Case"]


@dataclasses.dataclass(frozen=True)
class Target:
    """Where a path's sampled value goes in a :class:`~fuzzyflight.core.sim.Batch`: its mapping
    ``into`` (``plant``, ``gains`` or ``setup``), the dotted ``leaf`` there (a plant parameter, a
    gain, a setup leaf such as ``noise_std`` or ``d_input.waves.0.a``), the ``element`` of that
    leaf it sets (``()``: the whole leaf), and (gains) the controller it belongs to."""

    path: str
    into: str
    leaf: str
    element: tuple[int, ...] = ()
    controller: str | None = None


@dataclasses.dataclass(frozen=True)
class Case:
    """One (scenario, controller) pair: its compiled structure is shared by all its runs."""

    index: int
    scenario: int
    controller: str


def _base_value(base: Any, index: tuple[int, ...] | None, path: str, source: str | None) -> float:
    arr = np.asarray(base, dtype=float)
    if index is None:
        if arr.ndim != 0:
            raise ConfigError(
                f"{path!r} is an array of shape {arr.shape}; address one element, e.g. "
                f"{path}[{','.join('0' for _ in arr.shape)}]",
                source=source,
                key=f"params.{path}",
            )
        return float(arr)
    if len(index) != arr.ndim or any(i >= n for i, n in zip(index, arr.shape)):
        raise ConfigError(
            f"index {list(index)} is outside the shape {arr.shape} of {path.split('[')[0]!r}",
            source=source,
            key=f"params.{path}",
        )
    return float(arr[index])


@dataclasses.dataclass
class Campaign:
    """A campaign whose every path, bound and name has been checked (see :meth:`build`).

    Attributes
    ----------
    spec
        The campaign specification.
    scenarios
        The validated scenarios, in spec order.
    controllers
        Controller names per scenario.
    targets
        Per scenario, ``{path: Target}``.
    designs
        Per scenario, the :class:`~fuzzyflight.campaign._sampling.Design` (``rel`` is relative to
        that scenario's base values).
    cases
        Every (scenario, controller) pair.
    """

    spec: CampaignSpec
    scenarios: list[Scenario]
    controllers: list[list[str]]
    targets: list[dict[str, Target]]
    designs: list[Design]
    cases: list[Case]
    source: str | None = None
    _bases: dict[int, tuple] = dataclasses.field(default_factory=dict, repr=False)

    # -- construction ------------------------------------------------------------------
    @classmethod
    def load(cls, path: str | Path) -> "Campaign":
        """Read and validate a campaign TOML file."""
        return cls.build(load_spec(path), source=str(path))

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str = "<dict>") -> "Campaign":
        """Validate a campaign given as a (TOML-shaped) dictionary."""
        return cls.build(spec_from_dict(data, source=source), source=source)

    @classmethod
    def build(
        cls, spec: CampaignSpec, *, source: str | None = None, scenarios: list[Scenario] | None = None
    ) -> "Campaign":
        """Check every name, path and bound of ``spec``; nothing is compiled.

        Raises
        ------
        ConfigError
            Unknown scenario, controller or path (with the closest known paths), impossible
            bounds, values outside a parameter's declared range, zero runs.
        """
        if scenarios is None:
            scenarios = []
            for i, s in enumerate(spec.scenarios):
                try:
                    scenarios.append(load(s))
                except ConfigError as e:
                    raise (e if e.source else e.located(source, f"scenarios.{i}.")) from None
        ctrls: list[list[str]] = []
        for sc in scenarios:
            names_ = list(spec.controllers) if spec.controllers is not None else list(sc.spec.controllers)
            if not names_:
                raise ConfigError("no controllers to run", source=source, key="controllers")
            for j, n in enumerate(names_):
                registry.controller(n, source=source, key=f"controllers.{j}")
            ctrls.append(names_)
        targets, designs = [], []
        for si, sc in enumerate(scenarios):
            t, d = _resolve_params(spec, sc, ctrls[si], source)
            targets.append(t)
            designs.append(d)
        pairs = [(si, c) for si in range(len(scenarios)) for c in ctrls[si]]
        cases = [Case(k, si, c) for k, (si, c) in enumerate(pairs)]
        camp = cls(
            spec=spec,
            scenarios=scenarios,
            controllers=ctrls,
            targets=targets,
            designs=designs,
            cases=cases,
            source=source,
        )
        for case in camp.cases:  # every configured controller builds (gains, plant compatibility), and the
            camp._metric_plan(case)  # metrics read signals it has: errors now, not in every run's row
        return camp

    # -- identity and size ---------------------------------------------------------------
    @property
    def per_case(self) -> int:
        return self.designs[0].per_case

    @property
    def n_runs(self) -> int:
        return len(self.cases) * self.per_case

    @property
    def paths(self) -> list[str]:
        return list(self.spec.params)

    def digest(self) -> str:
        """The spec's digest plus each scenario's (what determines the results)."""
        import hashlib

        h = hashlib.sha256(self.spec.digest().encode())
        for sc in self.scenarios:
            h.update(sc.digest().encode())
        return h.hexdigest()

    def manifest(self) -> dict[str, Any]:
        """What the results store records of this campaign (``campaign.json``, with
        :meth:`payload` to rebuild it)."""
        return dict(
            kind="campaign",
            name=self.spec.name,
            n_runs=self.n_runs,
            per_case=self.per_case,
            cases=[
                dict(case=c.index, scenario=self.scenarios[c.scenario].name, controller=c.controller)
                for c in self.cases
            ],
            params=self.paths,
            grid=[d.path for d in self.designs[0].grid],
            **self.payload(),
        )

    def payload(self) -> dict[str, Any]:
        """Everything a worker needs to rebuild this campaign (JSON-compatible; scenarios inline)."""
        return dict(
            digest=self.digest(),
            spec=self.spec.model_dump(mode="json"),
            scenarios=[dict(source=sc.source, data=sc.resolved()) for sc in self.scenarios],
        )

    @classmethod
    def from_payload(cls, payload: dict[str, Any]) -> "Campaign":
        spec = CampaignSpec.model_validate(payload["spec"])
        scen = [from_dict(_toml.drop_none(s["data"]), source=s["source"]) for s in payload["scenarios"]]
        return cls.build(spec, scenarios=scen)

    # -- run indices ---------------------------------------------------------------------
    def locate(self, run: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(case, in-case index) of global run indices."""
        return np.divmod(np.asarray(run, dtype=np.int64), self.per_case)

    # -- building blocks of a chunk ----------------------------------------------------------
    def base_controller(self, case: Case):
        sc = self.scenarios[case.scenario]
        return sc.controller(case.controller, sc.nominal_plant())

    def recorded_values(self, case: Case, values: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The values of every path as recorded for ``case`` (``NaN`` for another controller's gains)."""
        targets = self.targets[case.scenario]
        return {
            p: (v if targets[p].controller in (None, case.controller) else np.full(len(v), np.nan))
            for p, v in values.items()
        }

    def base(self, case: Case) -> tuple:
        """``(plant, setup, controller)`` that every run of ``case`` shares: the true plant, its
        setup and the controller built from the nominal plant, built once per case (AFFLC builds
        its γ table)."""
        if case.index not in self._bases:
            sc = self.scenarios[case.scenario]
            plant = sc.true_plant()
            self._bases[case.index] = (plant, sc.setup(plant), self.base_controller(case))
        return self._bases[case.index]

    def _metric_plan(self, case: Case):
        """The metrics of ``case``'s scenario resolved against its signals (names checked)."""
        from ..core.metrics import MetricPlan
        from ..core.run_setup import signal_table

        sc = self.scenarios[case.scenario]
        plant, setup, ctrl = self.base(case)
        return MetricPlan(
            sc.spec.metrics, {f"{g}.{s}": u for g, s, u, _ in signal_table(plant, ctrl, setup)}, source=sc.source
        )

    def log_bytes_per_run(self) -> int:
        """The largest log of one run over the cases (:func:`fuzzyflight.core.sim.log_bytes`): what
        bounds the default chunk size."""
        from ..core.run_setup import signal_table
        from ..core.sim import log_bytes

        out = 0
        for case in self.cases:
            plant, setup, ctrl = self.base(case)
            out = max(out, log_bytes(setup, signal_table(plant, ctrl, setup)))
        return out

    def batch(self, case: Case, local: np.ndarray) -> "Batch":
        """What varies across the runs ``local`` of ``case``: their noise seeds and, per run, the
        full value of every plant parameter, gain of this case's controller and setup leaf that
        a path samples (the base value with the sampled elements written in)."""
        from ..core.sim import Batch

        design = self.designs[case.scenario]
        values = design.values(local)
        n = len(local)
        plant, setup, ctrl = self.base(case)
        base = {"plant": plant, "gains": ctrl, "setup": setup}
        edits: dict[str, dict[str, np.ndarray]] = {k: {} for k in base}
        for t in self.targets[case.scenario].values():
            if t.controller not in (None, case.controller):
                continue
            leaves = edits[t.into]
            if t.leaf not in leaves:
                leaves[t.leaf] = np.repeat(np.asarray(_leaf(base[t.into], t.leaf), dtype=float)[None], n, axis=0)
            leaves[t.leaf][(slice(None), *t.element)] = values[t.path]
        return Batch(seeds=design.seeds(local), **edits)


def _leaf(obj: Any, leaf: str) -> Any:
    """The value at dotted path ``leaf`` of ``obj`` (a number indexes a tuple)."""
    for part in leaf.split("."):
        obj = obj[int(part)] if part.isdigit() else getattr(obj, part)
    return obj


#: numeric fields of a ``[[disturbances]]`` entry -> the Waveform leaf they fill (fuzzyflight.core.signals.waveform)
_DIST_FIELDS = {"value": "a", "amplitude": "a", "slope": "a", "t0": "t0", "t1": "t1", "frequency": "f", "phase": "phi"}


def _disturbance_target(path: str, sc: Scenario, i: int, field: str):
    """Target, base value, bounds and unit of field ``field`` of disturbance ``i`` of ``sc``."""
    entry = sc.spec.disturbances[i]
    group, _, sig = entry.channel.partition(".")
    signals = disturbance_channels(sc.plant_class())[group]
    unit = {"frequency": "Hz", "phase": "rad", "t0": "s", "t1": "s"}.get(field, signals[names(signals).index(sig)].unit)
    bounds = {"frequency": (0.0, math.inf), "t0": (0.0, math.inf), "t1": (0.0, math.inf)}.get(
        field, (-math.inf, math.inf)
    )
    channel, w, k = sc.disturbance_slot(i)
    t = Target(path, "setup", f"{channel}.waves.{w}.{_DIST_FIELDS[field]}", (k,))
    return t, float(getattr(entry, field)), bounds, unit


def _resolve_params(
    spec: CampaignSpec, sc: Scenario, ctrls: list[str], source: str | None
) -> tuple[dict[str, Target], Design]:
    """Targets and distributions of every path for scenario ``sc``."""
    pcls = sc.plant_class()
    pinfo = pcls.parameters()
    true = sc.true_plant()
    nominal = sc.nominal_plant()
    states, outputs = names(pcls.state_signals), names(pcls.output_signals)
    known = (
        [f"plant.{p}" for p in pinfo]
        + [f"controller.{c}.{g}" for c in ctrls for g in registry.controller(c).parameters()]
        + [f"scenario.noise.{o}" for o in outputs]
        + [f"scenario.initial_state.{s}" for s in states]
        + [f"scenario.events.{i}.{f}" for i in range(len(sc.spec.events)) for f in ("value", "t")]
        + [
            f"scenario.disturbances.{i}.{f}"
            for i, d in enumerate(sc.spec.disturbances)
            for f in _DIST_FIELDS
            if getattr(d, f) is not None
        ]
    )
    setup = sc.setup(true)
    order = sorted(range(len(sc.spec.events)), key=lambda i: sc.spec.events[i].t)  # Setup sorts events by time
    targets: dict[str, Target] = {}
    rnd: list[Distribution] = []
    grid: list[Distribution] = []
    where = f"{source}" if len(spec.scenarios) == 1 or source is None else f"{source} (scenario {sc.name!r})"
    for path, p in spec.params.items():
        head, _, rest = path.partition(".")
        if head == "plant":
            name, idx = split_element(rest, source=where, key=f"params.{path}")
            if name not in pinfo:
                raise unknown_path(path, known, source=where)
            info = pinfo[name]
            base = _base_value(getattr(true, name), idx, path, where)
            t = Target(path, "plant", name, idx or ())
            bounds, unit = info.bounds, info.unit
        elif head == "controller":
            cname, _, gain = rest.rpartition(".")
            gname, idx = split_element(gain, source=where, key=f"params.{path}")
            if cname not in ctrls:
                if cname in registry.controllers():
                    raise ConfigError(
                        f"controller {cname!r} is not run by this campaign (running: {', '.join(ctrls)})",
                        source=where,
                        key=f"params.{path}",
                    )
                raise unknown_path(path, known, source=where)
            cinfo = registry.controller(cname).parameters()
            if gname not in cinfo:
                raise unknown_path(path, known, source=where)
            info = cinfo[gname]
            base = _base_value(getattr(sc.controller(cname, nominal), gname), idx, path, where)
            t = Target(path, "gains", gname, idx or (), controller=cname)
            bounds, unit = info.bounds, info.unit
        elif head == "scenario":
            parts = rest.split(".")
            if len(parts) == 2 and parts[0] == "noise" and parts[1] in outputs:
                slot = outputs.index(parts[1])
                t = Target(path, "setup", "noise_std", (slot,))
                base, bounds, unit = float(setup.noise_std[slot]), (0.0, math.inf), pcls.output_signals[slot].unit
            elif len(parts) == 2 and parts[0] == "initial_state" and parts[1] in states:
                slot = states.index(parts[1])
                t = Target(path, "setup", "x0", (slot,))
                bounds = tuple(sc.spec.bounds.get(parts[1], (-math.inf, math.inf)))
                base, unit = float(setup.x0[slot]), pcls.state_signals[slot].unit
            elif (
                len(parts) == 3
                and parts[0] == "events"
                and parts[2] == "value"
                and parts[1].isdigit()
                and int(parts[1]) < len(sc.spec.events)
            ):
                ev = sc.spec.events[int(parts[1])]
                t = Target(path, "setup", "events.value", (order.index(int(parts[1])),))
                base = ev.value
                bounds = pinfo[ev.param].bounds if ev.op == "set" else (-math.inf, math.inf)
                unit = pinfo[ev.param].unit if ev.op != "scale" else "-"
            elif (
                len(parts) == 3
                and parts[0] == "events"
                and parts[2] == "t"
                and parts[1].isdigit()
                and int(parts[1]) < len(sc.spec.events)
            ):
                # the events keep the order of their nominal times (the Setup's static order)
                t = Target(path, "setup", "events.t", (order.index(int(parts[1])),))
                base, bounds, unit = sc.spec.events[int(parts[1])].t, (0.0, sc.spec.time.duration), "s"
            elif (
                len(parts) == 3
                and parts[0] == "disturbances"
                and parts[1].isdigit()
                and int(parts[1]) < len(sc.spec.disturbances)
                and parts[2] in _DIST_FIELDS
                and getattr(sc.spec.disturbances[int(parts[1])], parts[2]) is not None
            ):
                t, base, bounds, unit = _disturbance_target(path, sc, int(parts[1]), parts[2])
            else:
                raise unknown_path(path, known, source=where)
        else:
            raise unknown_path(path, known, source=where)
        d = make_distribution(path, p, base, bounds, unit, source=where)
        (grid if d.is_grid else rnd).append(d)
        targets[path] = t
    design = Design(seed=spec.seed, n_replicates=spec.runs, sampler=spec.sampler, random=tuple(rnd), grid=tuple(grid))
    return targets, design

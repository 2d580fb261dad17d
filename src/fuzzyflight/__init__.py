"""fuzzyflight: adaptive fuzzy flight control on a JAX float64 core.

The everyday API is available from the top-level package and imported lazily, on first use
(``import fuzzyflight`` imports neither JAX nor matplotlib nor any vehicle package)::

    import fuzzyflight as ff
    ff.configure(devices="cores")          # optional, first: shard batches over the CPU cores
    sc = ff.load_scenario("quadrotor-payload")
    plant = sc.true_plant()
    tr = ff.simulate(plant, sc.controller("afflc"), sc)
    bm = ff.batch_metrics(plant, sc.controller("afflc"), sc, ff.Batch(seeds=100), sc.spec.metrics)

The core computes in float64: JAX's ``jax_enable_x64`` is switched on when fuzzyflight is
imported (through ``JAX_ENABLE_X64`` if JAX is not imported yet, otherwise directly).
"""

from __future__ import annotations

import os as _os
import sys as _sys

from .core.lazy import lazy_namespace as _lazy_namespace

if "jax" in _sys.modules:
    _sys.modules["jax"].config.update("jax_enable_x64", True)
else:
    _os.environ["JAX_ENABLE_X64"] = "1"  # read by JAX when it is imported

__version__ = "0.1.0"

#: public name -> (module, attribute)
_LAZY = {
    "configure": (".runtime.devices", "configure"),
    "load_scenario": (".scenarios", "load"),
    "Scenario": (".scenarios", "Scenario"),
    "simulate": (".core.sim", "simulate"),
    "simulate_batch": (".core.sim", "simulate_batch"),
    "batch_metrics": (".core.sim", "batch_metrics"),
    "Batch": (".core.sim", "Batch"),
    "stack": (".core.sim", "stack"),
    "Setup": (".core.run_setup", "Setup"),
    "Timing": (".core.run_setup", "Timing"),
    "Events": (".core.run_setup", "Events"),
    "Channels": (".core.run_setup", "Channels"),
    "RunStatus": (".core.run_setup", "RunStatus"),
    "resolve_signal": (".core.run_setup", "resolve_signal"),
    "Trajectory": (".core.trajectory", "Trajectory"),
    "TrajectoryBatch": (".core.trajectory", "TrajectoryBatch"),
    "BatchMetrics": (".core.metrics", "BatchMetrics"),
    "MetricOptions": (".core.metrics", "MetricOptions"),
    "MetricKind": (".core.metrics", "MetricKind"),
    "metric_kind": (".core.metrics", "metric_kind"),
    "evaluate_metrics": (".core.metrics", "evaluate"),
    "pytree_dataclass": (".core.pytree", "pytree_dataclass"),
    "static": (".core.pytree", "static"),
    "param": (".core.params", "param"),
    "Plant": (".core.plant", "Plant"),
    "Controller": (".core.controller", "Controller"),
    "Outputs": (".core.controller", "Outputs"),
    "Signal": (".core.signals", "Signal"),
    "Reference": (".core.reference", "Reference"),
    "ConfigError": (".core.errors", "ConfigError"),
    "load_plugin": (".core.registry", "load_plugin"),
    "load_results": (".results_io", "load_results"),
    "load_run": (".results_io", "load_run"),
    "compare_results": (".results_io", "compare"),
}

__all__ = ["__version__", *_LAZY]


__getattr__, __dir__ = _lazy_namespace(__name__, _LAZY, globals())

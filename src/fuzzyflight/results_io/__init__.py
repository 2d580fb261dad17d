"""Results folders read back, compared, plotted and exported.

>>> import fuzzyflight as ff
>>> res = ff.load_results("results/quadrotor-payload")     # a `fuzzyflight run` folder
>>> res.metrics_wide()                                       # one row per metric, a column per controller
>>> res.trajectories["afflc"]["z"]                           # any logged signal
>>> ff.compare_results(["results/default", "results/tuned"])  # metrics side by side, differences

:func:`load_results` tells the folders apart by their manifest: a ``run`` folder gives
:class:`RunResults`, an experiment's :class:`ExperimentResults`, a campaign store a DataFrame of
one row per run (as :func:`fuzzyflight.campaign.load_results`).
"""

from __future__ import annotations

from fuzzyflight.core.lazy import lazy_namespace as _lazy_namespace

#: public name -> (module, attribute)
_LAZY = {
    "RunResults": ("._folder", "RunResults"),
    "ExperimentResults": ("._folder", "ExperimentResults"),
    "TRAJECTORY_FORMATS": ("._folder", "TRAJECTORY_FORMATS"),
    "load_results": ("._folder", "load_results"),
    "load_run": ("._folder", "load_run"),
    "load_experiment": ("._folder", "load_experiment"),
    "export_trajectories": ("._folder", "export_trajectories"),
    "add_trajectory_formats": ("._folder", "add_trajectory_formats"),
    "split_formats": ("._folder", "split_formats"),
    "compare": ("._compare", "compare"),
    "compare_figure": ("._compare", "compare_figure"),
    "plot_folder": ("._compare", "plot_folder"),
}

__all__ = list(_LAZY)


__getattr__, __dir__ = _lazy_namespace(__name__, _LAZY, globals())

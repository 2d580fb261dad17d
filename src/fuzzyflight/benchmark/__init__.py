"""Benchmarks: ``fuzzyflight benchmark NAME [--quick] [--runs N] [--seed S] [--dask local|ADDRESS]
[--store DIR] [--out DIR]``.

A plugin registers a benchmark as the experiment named ``benchmark-<NAME>`` (``reg.experiment``):
a function of keyword-only options ``quick``, ``runs``, ``seed``, ``dask`` (``"local"`` or a
scheduler address) and ``store`` (a folder that keeps finished work, so a run can be resumed)
that flies every controller of the benchmark × every scenario and returns an
:class:`~fuzzyflight.experiments.ExperimentReport` whose first table is the leaderboard. This
package knows no vehicle; the seed-000 quadrotor registers ``benchmark-quadrotor``
(``docs/benchmark.md``).
"""

from __future__ import annotations

PREFIX = "benchmark-"

__all__ = ["PREFIX"]

"""Campaigns: Monte Carlo and parameter sweeps over scenarios and controllers, run in vmapped
chunks on this machine or a Dask cluster, stored run by run in a Parquet dataset, summarised in a
report. See ``docs/campaigns.md``.

>>> from fuzzyflight.campaign import Campaign, run_campaign, load_results
>>> camp = Campaign.load("examples/campaigns/payload-mismatch.toml")   # validated, nothing compiled
>>> run_campaign(camp, "results/payload-mismatch", progress=True)      # resumable
>>> df = load_results("results/payload-mismatch")                      # one row per run

The names are imported lazily (so that ``fuzzyflight --help``, which loads :mod:`.cli`, imports
neither JAX nor pandas).
"""

from __future__ import annotations

from fuzzyflight.core.lazy import lazy_namespace as _lazy_namespace

#: public name -> (module, attribute)
_LAZY = {
    "Campaign": ("._campaign", "Campaign"),
    "CampaignSpec": ("._spec", "CampaignSpec"),
    "load_spec": ("._spec", "load_spec"),
    "spec_from_dict": ("._spec", "spec_from_dict"),
    "CampaignRun": ("._execute", "CampaignRun"),
    "DaskBackend": ("._execute", "DaskBackend"),
    "LocalBackend": ("._execute", "LocalBackend"),
    "run_campaign": ("._execute", "run_campaign"),
    "Store": ("._store", "Store"),
    "load_results": ("._store", "load_results"),
    "cvar": ("._report", "cvar"),
    "describe": ("._report", "describe"),
    "quantile": ("._report", "quantile"),
    "summary": ("._report", "summary"),
    "write_report": ("._report", "write_report"),
}

__all__ = list(_LAZY)


__getattr__, __dir__ = _lazy_namespace(__name__, _LAZY, globals())

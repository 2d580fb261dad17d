"""Campaigns: Monte Carlo and parameter sweeps over scenarios and controllers, run in vmapped
chunks on this machine or a Dask cluster, stored run by run in a Parquet dataset, summarised in a
report. See ``docs/campaigns.md``.

>>> from fuzzyflight.campaign import Campaign, run_campaign, load_results
>>> camp = Campaign.load("examples/campaigns/payload-mismatch.toml")   # validated, nothing compiled
>>> run_campaign(camp, "results/payload-mismatch", progress=True)      # resumable
>>> df = load_results("results/payload-mismatch")                      # one row per run
"""

from ._campaign import Campaign
from ._execute import CampaignRun, DaskBackend, LocalBackend, run_campaign
from ._report import cvar, summary, write_report
from ._spec import CampaignSpec, load_spec, spec_from_dict
from ._store import Store, load_results

__all__ = ["Campaign", "CampaignSpec", "CampaignRun", "DaskBackend", "LocalBackend", "Store", "cvar", "load_results",
           "load_spec", "run_campaign", "spec_from_dict", "summary", "write_report"]

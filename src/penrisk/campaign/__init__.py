"""Monte Carlo landing-risk campaigns: configs, sampling, the chunked runner, statistics.

>>> from penrisk.campaign import load_campaign, run_campaign
>>> cfg = load_campaign("campaigns/mml_mars_reference.toml")
>>> run_campaign(cfg, "result.nc")
"""

from penrisk.campaign.config import CampaignConfig, CampaignConfigError, load_campaign
from penrisk.campaign.engine import FAILURE_MODES, compute_chunk
from penrisk.campaign.runner import ResumeError, run_campaign

__all__ = ["CampaignConfig", "CampaignConfigError", "FAILURE_MODES", "ResumeError",
           "compute_chunk", "load_campaign", "run_campaign"]

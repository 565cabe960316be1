"""Measurement campaigns: drop tests read from CSV into xarray, and back.

See :mod:`penrisk.measurements.campaign` for the directory format.
"""

from penrisk.measurements.campaign import (
    MEASURED,
    SERIES_SIGNALS,
    STONES,
    CampaignError,
    campaign_impacts,
    read_campaign,
    read_soils,
    shipped_campaign_names,
    shipped_campaign_path,
    soils_of_campaign,
    tangent_ogive_radius_m,
    write_campaign,
)

__all__ = ["read_campaign", "read_soils", "campaign_impacts", "write_campaign",
           "shipped_campaign_path", "shipped_campaign_names", "soils_of_campaign", "tangent_ogive_radius_m",
           "CampaignError", "STONES", "MEASURED", "SERIES_SIGNALS"]

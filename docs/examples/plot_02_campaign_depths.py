"""
The depth distribution of a small campaign
==========================================

A Monte Carlo campaign samples the uncertain inputs of many impacts, runs them in
parallel kernel calls (consecutive chunks together) and judges each against the mission's success criteria.  This one
flies the Micro Mars Lander at 40-60 m/s onto two Mars terrains with uncertain soil
coefficients; 400 samples take a few seconds (a real campaign takes 10^4-10^6, see
:doc:`/campaigns`).
"""

# %%
# A campaign config
# -----------------
# The format is described in :doc:`/campaigns`; here the config is written to a
# temporary directory.
import tempfile
from pathlib import Path

workdir = Path(tempfile.mkdtemp(prefix="penrisk-gallery-"))
config = workdir / "small.toml"
config.write_text("""
[campaign]
name = "small_mars"
samples = 400
seed = 1

[probe]
preset = "mml"

[impact]
v0_mps = {dist = "uniform", low = 40.0, high = 60.0}

[success]
depth_min_m = 0.30
depth_max_m = 0.80
payload_max_g = 300.0

[soils.crusty]
preset = "mars-dem"
Cms = {dist = "lognormal", median = 85.0, sigma = 0.35}
Cd = {dist = "truncnormal", mean = 0.95, sd = 0.2, low = 0.3, high = 1.8}

[soils.blocky]
preset = "mars-dem"
Cms = {dist = "lognormal", median = 150.0, sigma = 0.35}

[terrains.plains]
soils = {crusty = 1.0}
rock_abundance = 0.0

[terrains.rocky]
soils = {crusty = 0.5, blocky = 0.5}
rock_abundance = 0.15
""")

# %%
# Run it
# ------
# :func:`penrisk.campaign.run_campaign <penrisk.campaign.runner.run_campaign>` writes one netCDF dataset with a row per sample;
# :func:`penrisk.campaign.query.query` answers the campaign's questions from it.
from penrisk.campaign import load_campaign, run_campaign
from penrisk.campaign.query import format_query, query

cfg = load_campaign(config)
result_path = workdir / "small.nc"
run_campaign(cfg, result_path, progress=False)
print(format_query(query(result_path, terrain="plains")))

# %%
# Depth distributions
# -------------------
# One panel per terrain: the density of the final depth, the success window shaded,
# the 1st, 50th and 99th percentiles marked.
from penrisk.plotting.campaign import plot_depth_distributions

fig = plot_depth_distributions(result_path)

# sphinx_gallery_start_ignore
import shutil

shutil.rmtree(workdir, ignore_errors=True)
# sphinx_gallery_end_ignore

"""Soil presets.

Sources: the reference paper's Table 3 (DEM Mars soil) and Table 4 (WF 34 quartz sand and
Syar, after Wippermann et al.), with the docs/model/baseline.md choices for what the tables lack.
"""

import math

from penrisk.parameters import Soil

# Wall friction, where the paper gives none (docs/model/baseline.md choice): mu = tan(2 phi / 3).
def _wall_friction(phi_deg: float) -> float:
    return math.tan(math.radians(2.0 * phi_deg / 3.0))


# WF 34 quartz sand, Table 4: 1.4 g/cm^3, 15 MPa, phi 32 deg, cohesionless.
# Cd and Cms are first guesses, not a calibration: chosen so the baseline roughly reproduces
# tests #3/#4 (9.6 m/s: 0.63 m and 15 g against 0.60-0.62 m and about 13 g measured); `penrisk calibrate` refines them.
WF34 = Soil(
    name="wf34",
    rho_kgm3=1400.0,
    E_Pa=15e6,
    nu=0.3,
    mu=_wall_friction(32.0),
    phi_deg=32.0,
    Cd=0.8,
    Cms=20.0,
    cohesion_Pa=0.0,
    source="Quartz sand WF 34, paper Table 4; nu = 0.3 and mu = tan(2 phi/3) (docs/model/baseline.md "
           "choices); Cd, Cms first guesses matching tests #3/#4 roughly",
)

# Syar (crushed basaltic sand and dust), Table 4: 1.5 g/cm^3, 124 MPa, phi 54.8 deg,
# cohesion 4.02 kPa.  Cd, Cms: first guesses for the loose tests #7/#8 (about 0.7 m); the
# paper (Fig. 26) found Syar compaction-dominated: higher Cms, lower Cd than WF 34.
SYAR = Soil(
    name="syar",
    rho_kgm3=1500.0,
    E_Pa=124e6,
    nu=0.3,
    mu=_wall_friction(54.8),
    phi_deg=54.8,
    Cd=0.3,
    Cms=20.0,
    cohesion_Pa=4020.0,
    source="Syar, paper Table 4; nu = 0.3 and mu = tan(2 phi/3) (docs/model/baseline.md choices); Cd, "
           "Cms first guesses for tests #7/#8",
)

# DEM Mars soil, Table 3.  Its row "Density 1e7 Pa" carries a modulus unit: read as
# E_s = 1e7 Pa; rho = 1500 kg/m^3 (Mars regolith 1100-1700); nu 0.28 and friction 0.5 from
# Table 3; phi 30 deg.  Cms = 85, Cd = 0.95: the paper's fit to its DEM runs (section 2.3).
MARS_DEM = Soil(
    name="mars-dem",
    rho_kgm3=1500.0,
    E_Pa=1e7,
    nu=0.28,
    mu=0.5,
    phi_deg=30.0,
    Cd=0.95,
    Cms=85.0,
    cohesion_Pa=0.0,
    source="DEM Mars soil, paper Table 3 and section 2.3 (Cms = 85, Cd = 0.95); E_s = 1e7 Pa, "
           "rho = 1500 kg/m^3, phi = 30 deg (docs/model/baseline.md choices)",
)

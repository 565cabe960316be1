"""The schema of quantities: every input and output of penrisk, declared once.

Each :class:`Quantity` carries its name (the name it has in every table, dataset, CSV
column and JSON key), its units (UDUNITS-2 strings, as CF requires), its ``long_name``,
its valid range and a description.  The kernel layout (:mod:`penrisk.core.layout`),
``simulate``, campaign results, drop-test parsing, ``compare`` and calibration all read
units and names from here, so that one quantity never has two units or two names.

Choices made once:

- Decelerations are dimensionless, ``units = "1"``, with a ``long_name`` that ends "in
  units of standard gravity" (g0 = 9.80665 m s-2).  ``"g0"`` is not a unit (UDUNITS
  reads it as gram to the power 0) and ``"g"`` is the gram.
- Angles are ``"degree"``; the limiter crush is reported in ``"mm"`` under the name
  ``crush_mm`` (the kernel keeps metres internally, see :data:`KERNEL_SCALE`).
- Booleans are CF flags: stored as 0/1 with ``flag_values`` and ``flag_meanings``.

This module imports nothing of penrisk: it is the bottom layer, below the kernel.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

G0_MPS2 = 9.80665
"""Standard gravity [m s-2] (CGPM 1901): the unit of every deceleration output."""

IN_G0 = "in units of standard gravity"
"""The ``long_name`` ending of every deceleration, whose ``units`` are ``"1"``."""


@dataclass(frozen=True)
class Quantity:
    """One named quantity.

    Parameters
    ----------
    name : str
        Its name in every table, dataset and file.
    units : str
        UDUNITS-2 units (``"1"`` for dimensionless).
    long_name : str
        What it is, in words (CF ``long_name``).
    valid_min, valid_max : float
        The physically meaningful range, both ends included; ``-inf``/``inf`` if open.
    description : str
        A longer note: convention, sign, where it comes from.
    flag : bool
        A boolean, written as a CF flag (0/1).
    """

    name: str
    units: str
    long_name: str
    valid_min: float = -math.inf
    valid_max: float = math.inf
    description: str = ""
    flag: bool = False

    def attrs(self, long_name: str | None = None) -> dict:
        """CF attributes of a variable holding this quantity."""
        out: dict = {"units": self.units, "long_name": long_name or self.long_name}
        if self.flag:
            out.update(flag_values=np.array([0, 1], dtype=np.int8), flag_meanings="false true")
            out.pop("units")  # CF: a flag variable has no units
        else:
            if math.isfinite(self.valid_min):
                out["valid_min"] = self.valid_min
            if math.isfinite(self.valid_max):
                out["valid_max"] = self.valid_max
        if self.description:
            out["comment"] = self.description
        return out


def _q(name, units, long_name, lo=-math.inf, hi=math.inf, description="", flag=False):
    return Quantity(name, units, long_name, float(lo), float(hi), description, flag)


_INF = math.inf

# ---- inputs of one impact, in the order of the kernel's input row ------------------
IMPACT_INPUTS = (
    _q("v0_mps", "m s-1", "impact velocity", 0, _INF, "positive downward"),
    _q("gravity_mps2", "m s-2", "local gravity", 0, _INF, "0 is allowed (the drag oracle)"),
    _q("m_prim_kg", "kg", "mass of the primary structure", 0, _INF),
    _q("m_payload_kg", "kg", "mass of the payload", 0, _INF),
    _q("has_limiter", "1", "the payload sits on a load limiter", 0, 1,
       "1: payload on a load limiter; 0: rigid, one body"),
    _q("f_lim_N", "N", "load limiter crush force", 0, _INF),
    _q("k_ll_Npm", "N m-1", "load limiter elastic stiffness", 0, _INF),
    _q("stroke_m", "m", "usable crush stroke of the load limiter", 0, _INF),
    _q("k_stop_Npm", "N m-1", "hard stop and payload guard stiffness", 0, _INF,
       "default 50 k_ll_Npm"),
    _q("guard_m", "m", "payload lift-off allowed before the guard", 0, _INF),
    _q("diameter_m", "m", "body diameter", 0, _INF),
    _q("body_length_m", "m", "full body length, nose and cylinder", 0, _INF),
    _q("nose_length_m", "m", "ogive nose length", 0, _INF, "read by effects only"),
    _q("ogive_radius_m", "m", "ogive radius", 0, _INF, "read by effects only"),
    _q("rho_kgm3", "kg m-3", "soil bulk density", 0, _INF),
    _q("E_Pa", "Pa", "soil elastic modulus", 0, _INF),
    _q("nu", "1", "soil Poisson ratio", 0, 0.5),
    _q("mu", "1", "soil-wall friction coefficient", 0, _INF),
    _q("K0", "1", "lateral earth pressure coefficient at rest", 0, _INF,
       "Jaky: 1 - sin(phi) when not given"),
    _q("Cd", "1", "dispersion drag coefficient", 0, _INF),
    _q("Cms", "1", "mechanical strength (bearing) coefficient", 0, _INF),
    _q("dt_s", "s", "integration step (RK23)", 0, _INF),
    _q("rock_diameter_m", "m", "diameter of the rock the nose meets", 0, _INF, "0: no rock"),
    _q("rock_mass_kg", "kg", "mass of the rock the nose meets", 0, _INF),
    _q("rock_bluntness", "1", "bearing and drag of a nose-riding rock relative to its disc",
       0, _INF),
    _q("depth_tol_m", "m", "depth tolerance of the adaptive step control", 0, _INF,
       "0: a fixed step dt_s; > 0: each step chosen for this depth accuracy, dt_s the first"),
    _q("peak_rel_tol", "1", "relative tolerance of the peak decelerations", 0, _INF,
       "read with depth_tol_m > 0"),
)

# ---- other inputs -------------------------------------------------------------------
OTHER_INPUTS = (
    _q("phi_deg", "degree", "soil friction angle", 0, 90),
    _q("S_number", "1", "Young's soil penetrability index S", 0, _INF),
    _q("cohesion_Pa", "Pa", "soil cohesion", 0, _INF),
    _q("strength_Pa", "Pa", "soil bearing strength at zero overburden", 0, _INF,
       "c N_c of a cemented crust, the crushing pressure of ice; 0 for granular soils"),
    _q("thickness_m", "m", "thickness of a soil layer", 0, _INF),
    _q("rock_density_kgm3", "kg m-3", "rock density", 0, _INF),
    _q("stroke_mm", "mm", "usable crush stroke of the load limiter", 0, _INF,
       "as drop-test tables give it; the kernel reads stroke_m"),
    _q("stone_diameter_m", "m", "diameter of the stones at a drop test's impact site", 0, _INF),
    _q("t_max_s", "s", "give-up time of one impact", 0, _INF),
    # planar (off-vertical) impacts, docs/model/planar.md
    _q("path_angle_deg", "degree", "flight path angle from vertical at impact", -90, 90,
       "positive: moving downrange (+x)"),
    _q("attack_deg", "degree", "angle of attack: body axis from the velocity at impact",
       -90, 90, "positive: the nose turned further downrange than the velocity"),
    _q("pitch_rate_dps", "degree s-1", "pitch rate of the body at impact", -_INF, _INF,
       "positive: the nose turning downrange"),
    _q("slope_deg", "degree", "ground slope", -90, 90,
       "positive: the ground rises downrange (a probe moving downrange meets it head on)"),
    _q("cg_from_nose_m", "m", "primary structure's centre of mass behind the nose tip",
       0, _INF, "default: half the body length"),
    _q("pitch_inertia_kgm2", "kg m2", "primary structure's pitch inertia about its centre "
       "of mass", 0, _INF, "default: a uniform solid cylinder of the body's size"),
    _q("payload_seat_from_nose_m", "m", "payload seat behind the nose tip", 0, _INF,
       "default: the primary's centre of mass"),
)

# ---- results of one impact ----------------------------------------------------------
IMPACT_RESULTS = (
    _q("depth_m", "m", "penetration depth of the nose tip", 0, _INF,
       "deepest point reached (Hermite peak within the step)"),
    _q("payload_peak_g", "1", f"peak payload deceleration {IN_G0}", -_INF, _INF,
       "max F_LL / (m_payload g0)"),
    _q("nose_peak_g", "1", f"peak nose deceleration {IN_G0}", -_INF, _INF,
       "max (F_soil - F_LL) / (m_prim g0)"),
    _q("crush_mm", "mm", "final plastic crush of the load limiter", 0, _INF),
    _q("bottomed", "1", "the load limiter ran out of stroke under load", flag=True),
    _q("timed_out", "1", "t_max was reached before both bodies stopped", flag=True),
    _q("t_stop_s", "s", "time when both bodies stopped moving down", 0, _INF),
    _q("exposed_length_m", "m", "body length left above the surface", -_INF, _INF,
       "body_length_m - depth_m"),
    _q("payload_pulse_s", "s", "time the payload deceleration stays above half its peak",
       0, _INF),
    _q("diverged", "1", "the integration diverged (NaN or runaway): outputs are not valid",
       flag=True),
    _q("energy_residual", "1", "relative error of the work-energy balance", -_INF, _INF,
       "(E_in - E_out) / E_in"),
    _q("n_steps", "1", "RK23 steps taken (a second pass of the step control included)", 0,
       _INF),
    _q("max_step_error_m", "m", "largest embedded error estimate of the depth in one step",
       0, _INF),
    _q("dt_min_s", "s", "smallest RK23 step taken", 0, _INF),
    _q("dt_max_s", "s", "largest RK23 step taken", 0, _INF),
    _q("n_rejected", "1", "RK23 steps rejected by the step control and retried", 0, _INF),
    _q("tolerance_missed", "1",
       "a step at the smallest allowed size, or the second pass on the hard stop, missed "
       "the tolerances: accuracy not assured",
       flag=True),
)

# ---- results of a planar (off-vertical) impact, besides IMPACT_RESULTS' ------------
PLANAR_RESULTS = (
    _q("tilt_deg", "degree", "final tilt of the body axis from vertical", -180, 180,
       "positive: the nose toward downrange (+x)"),
    _q("lateral_m", "m", "lateral offset of the nose tip at rest from its entry point",
       -_INF, _INF, "along the ground surface, positive downrange"),
    _q("path_length_m", "m", "length of the nose tip's path in the soil", 0, _INF),
    _q("payload_lateral_peak_g", "1", f"peak lateral (across the axis) payload load {IN_G0}",
       0, _INF, "the load that turns the payload with the body, over its weight unit"),
    _q("payload_angular_peak_radps2", "rad s-2", "peak angular acceleration of the body",
       0, _INF),
    _q("ricochet", "1", "the nose left the ground again (a ricochet or a broach)", flag=True),
    _q("embedded_length_m", "m", "length of the body axis below the surface at rest", 0,
       _INF),
)

PLANAR_TRACE_CHANNELS = (
    _q("x_m", "m", "nose tip position along the surface (downrange)"),
    _q("theta_deg", "degree", "body axis from the ground's normal"),
    _q("vx_mps", "m s-1", "nose tip velocity along the surface"),
    _q("vz_mps", "m s-1", "nose tip velocity into the ground"),
    _q("omega_dps", "degree s-1", "pitch rate"),
    _q("compression_m", "m", "load limiter compression"),
    _q("F_axial_N", "N", "soil force along the axis (bearing, drag, friction)"),
    _q("F_lateral_N", "N", "soil force across the axis, on the shaft's side"),
    _q("M_soil_Nm", "N m", "soil moment about the primary's centre of mass"),
    _q("payload_lateral_N", "N", "lateral load on the payload"),
)

# ---- time series of one impact ------------------------------------------------------
TRACE_CHANNELS = (
    _q("time", "s", "time since impact"),
    _q("z_m", "m", "nose tip depth below the surface"),
    _q("v_mps", "m s-1", "primary velocity (positive down)"),
    _q("y_m", "m", "payload position (positive down, 0 at impact)"),
    _q("u_mps", "m s-1", "payload velocity (positive down)"),
    _q("F_ms_N", "N", "soil bearing (mechanical strength) force"),
    _q("F_dd_N", "N", "dispersion drag force"),
    _q("F_fr_N", "N", "shaft friction force"),
    _q("F_eff_N", "N", "force added by switched-on effects"),
    _q("F_LL_N", "N", "load limiter force on the payload"),
    _q("payload_g", "1", f"payload accelerometer: deceleration {IN_G0}"),
    _q("nose_g", "1", f"nose accelerometer: deceleration {IN_G0}"),
)

# ---- measured time series of a drop test (on the test's own sample times) -------------
DROP_TEST_SERIES = (
    _q("series_t_s", "s", "time since impact of the measured sample"),
    _q("series_payload_g", "1", f"payload deceleration {IN_G0}"),
    _q("series_nose_g", "1", f"nose deceleration {IN_G0}"),
    _q("series_depth_m", "m", "nose tip depth below the surface"),
)

# ---- a Monte Carlo campaign's own variables -----------------------------------------
CAMPAIGN_VARIABLES = (
    _q("sample", "1", "sample index (row of the campaign's design)"),
    _q("terrain", "1", "terrain"),
    _q("design", "1", "design index (grid over [design])"),
    _q("replicate", "1", "randomised replicate (sobol sampler; 0 otherwise)"),
    _q("soil_class", "1", "soil class"),
    _q("rock_hit", "1", "the nose met a rock", flag=True),
    _q("rock_abundance", "1", "rock abundance k of the terrain (fraction of area)", 0, 1),
    _q("success", "1", "landing success (all criteria met)", flag=True),
    _q("failure_mode", "1", "first failure cause"),
    _q("ice_table_depth_m", "m", "depth of the ice table below the surface", 0, _INF,
       "NaN where the terrain has no ice table"),
    _q("stop_layer", "1", "stratum of the soil profile the nose stopped in", 1, _INF,
       "1 the top one (the only one on homogeneous ground), counted down to the base"),
    _q("stopped_on_ice", "1", "the nose stopped at or below the ice table", flag=True),
)

SCHEMA: dict[str, Quantity] = {q.name: q for group in (
    IMPACT_INPUTS, OTHER_INPUTS, IMPACT_RESULTS, PLANAR_RESULTS, TRACE_CHANNELS,
    PLANAR_TRACE_CHANNELS, DROP_TEST_SERIES, CAMPAIGN_VARIABLES)
    for q in group}
"""Every quantity by name."""

KERNEL_SCALE = {"crush_mm": ("crush_m", 1e3)}
"""Results the kernel computes in other SI units: ``{result: (kernel output, factor)}``."""


def quantity(name: str) -> Quantity:
    """The :class:`Quantity` called ``name`` (a ``KeyError`` names it when unknown)."""
    try:
        return SCHEMA[name]
    except KeyError:
        raise KeyError(f"{name!r} is not a quantity of penrisk's schema") from None


def units(name: str) -> str:
    """The UDUNITS units of ``name``."""
    return quantity(name).units


def attrs(name: str, long_name: str | None = None) -> dict:
    """CF attributes of a variable holding ``name`` (``long_name`` overrides the schema's)."""
    return quantity(name).attrs(long_name)


def flag_attrs(long_name: str) -> dict:
    """CF attributes of a boolean variable (stored 0/1) that is no quantity of the schema."""
    return {"long_name": long_name, "flag_values": np.array([0, 1], dtype=np.int8),
            "flag_meanings": "false true"}


def unit_label(name: str) -> str:
    """The units as a reader writes them in a table or an axis label: ``g`` for
    decelerations in g0, ``-`` for other dimensionless quantities."""
    q = quantity(name)
    if q.units == "1":
        return "g" if IN_G0 in q.long_name else "-"
    return q.units.replace(" s-1", "/s").replace(" s-2", "/s^2").replace(" m-3", "/m^3") \
        .replace(" m-1", "/m")


def dataset_attrs(title: str, source: str, history: str | None = None,
                  extra: Mapping | None = None) -> dict:
    """The global attributes every penrisk netCDF file carries (CF-1.10)."""
    import datetime

    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    out = {"Conventions": "CF-1.10", "title": title, "source": source,
           "history": history or f"{stamp} written by {source}"}
    out.update(extra or {})
    return out

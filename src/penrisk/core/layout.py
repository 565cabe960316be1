"""The flat layouts the compiled kernel reads and writes.

The kernel never sees a Python object: one impact is one float64 row of ``INPUTS``
(raw SI values, named like the dataclass fields), and its result is one float64 row of
``OUTPUTS``.  Module-level integer constants are compile-time constants for numba, so
``row[V0]`` costs a load at a fixed offset.  Effect parameters ``theta`` follow the base
inputs, from column ``N_INPUTS`` on, in the order the model variant declares them.
"""

from __future__ import annotations

# ---- input row ------------------------------------------------------------------
INPUTS = (
    "v0_mps",          # impact velocity [m/s], > 0, downward
    "gravity_mps2",    # local gravity [m/s^2] (0 allowed: the drag oracle)
    "m_prim_kg",       # primary structure [kg]
    "m_payload_kg",    # payload [kg]
    "has_limiter",     # 1.0: payload on a load limiter; 0.0: rigid, one body
    "f_lim_N",         # limiter crush force [N]
    "k_ll_Npm",        # limiter elastic stiffness [N/m]
    "stroke_m",        # usable crush stroke [m]
    "k_stop_Npm",      # hard stop and guard stiffness [N/m]
    "guard_m",         # payload lift-off allowed before the guard [m]
    "diameter_m",      # body diameter [m]
    "body_length_m",   # full body length, nose and cylinder [m]
    "nose_length_m",   # ogive nose length [m] (effects only)
    "ogive_radius_m",  # ogive radius [m] (effects only)
    "rho_kgm3",        # soil density [kg/m^3]
    "E_Pa",            # soil elastic modulus [Pa]
    "nu",              # soil Poisson ratio [-]
    "mu",              # wall friction coefficient [-]
    "K0",              # lateral earth pressure coefficient [-]
    "Cd",              # dispersion drag coefficient [-]
    "Cms",             # mechanical strength coefficient [-]
    "dt_s",            # RK23 step [s]
    "rock_diameter_m", # diameter of the rock the nose meets [m]; 0: no rock
    "rock_mass_kg",    # its mass [kg]
    "rock_bluntness",  # bearing and drag of a nose-riding rock relative to its disc [-]
)
(V0, GRAV, M_PRIM, M_PL, HAS_LL, F_LIM, K_LL, STROKE, K_STOP, GUARD, DIAM, L_BODY, L_NOSE,
 R_OGIVE, RHO, E_SOIL, NU, MU, K0, CD, CMS, DT, ROCK_D, ROCK_M, ROCK_BLUNT) = range(len(INPUTS))
N_INPUTS = len(INPUTS)

# ---- output row -----------------------------------------------------------------
OUTPUTS = (
    "depth_m",             # deepest nose-tip depth (Hermite peak) [m]
    "payload_peak_g",      # max F_LL / (m_pl g0) [g0]
    "nose_peak_g",         # max (F_soil - F_LL) / (m_prim g0) [g0]
    "crush_m",             # final plastic crush of the limiter [m]
    "bottomed",            # 1.0 if the limiter ran out of stroke under load
    "timed_out",           # 1.0 if t_max was reached before both bodies stopped
    "t_stop_s",            # time when both bodies stopped moving down [s]
    "exposed_length_m",    # L_body - depth [m]
    "payload_pulse_s",     # time the payload deceleration stays above half its peak [s]
    "diverged",            # 1.0 if the state became NaN/inf or ran away
    "energy_residual",     # (E_in - E_out) / E_in of the work balance [-]
    "n_steps",             # RK23 steps taken [-]
    "max_step_error_m",    # largest embedded (2nd vs 3rd order) depth error of a step [m]
)
(O_DEPTH, O_PAYLOAD_G, O_NOSE_G, O_CRUSH, O_BOTTOMED, O_TIMED_OUT, O_T_STOP, O_EXPOSED,
 O_PULSE, O_DIVERGED, O_ENERGY, O_NSTEPS, O_STEP_ERR) = range(len(OUTPUTS))
N_OUTPUTS = len(OUTPUTS)

# ---- trace channels (recorded for the impacts asked for only) -------------------
TRACE = (
    ("t_s", "s", "time since impact"),
    ("z_m", "m", "nose tip depth below the surface"),
    ("v_mps", "m/s", "primary velocity (positive down)"),
    ("y_m", "m", "payload position (positive down, 0 at impact)"),
    ("u_mps", "m/s", "payload velocity (positive down)"),
    ("F_ms_N", "N", "soil bearing (mechanical strength) force"),
    ("F_dd_N", "N", "dispersion drag force"),
    ("F_fr_N", "N", "shaft friction force"),
    ("F_eff_N", "N", "force added by switched-on effects"),
    ("F_LL_N", "N", "load limiter force on the payload"),
    ("payload_g", "1", "payload accelerometer, deceleration in g0"),
    ("nose_g", "1", "nose accelerometer, deceleration in g0"),
)
N_TRACE = len(TRACE)

G0 = 9.80665  # the unit of every peak-g output [m/s^2]

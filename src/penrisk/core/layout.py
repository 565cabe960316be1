"""The flat layouts the compiled kernel reads and writes.

The kernel never sees a Python object: one impact is one float64 row of ``INPUTS``
(raw SI values, named like the dataclass fields), and its result is one float64 row of
``OUTPUTS``.  Names, units and meanings are those of :mod:`penrisk.core.quantities`; the
kernel keeps every value in SI (the crush in metres, reported as ``crush_mm``).  Module-level integer constants are compile-time constants for numba, so
``row[V0]`` costs a load at a fixed offset.  Effect parameters ``theta`` follow the base
inputs, from column ``N_INPUTS`` on, in the order the model variant declares them.
"""

from __future__ import annotations

from penrisk.core.quantities import G0_MPS2, IMPACT_INPUTS, TRACE_CHANNELS

# ---- input row: the quantities of penrisk.core.quantities.IMPACT_INPUTS, in order ---
INPUTS = tuple(q.name for q in IMPACT_INPUTS)
(V0, GRAV, M_PRIM, M_PL, HAS_LL, F_LIM, K_LL, STROKE, K_STOP, GUARD, DIAM, L_BODY, L_NOSE,
 R_OGIVE, RHO, E_SOIL, NU, MU, K0, CD, CMS, DT, ROCK_D, ROCK_M, ROCK_BLUNT, DEPTH_TOL,
 PEAK_TOL) = range(len(INPUTS))
N_INPUTS = len(INPUTS)

# ---- output row -----------------------------------------------------------------
OUTPUTS = (
    "depth_m",             # deepest nose-tip depth (Hermite peak) [m]
    "payload_peak_g",      # max F_LL / (m_pl g0) [g0]
    "nose_peak_g",         # max (F_soil - F_LL) / (m_prim g0) [g0]
    "crush_m",             # final plastic crush of the limiter [m] (results: crush_mm)
    "bottomed",            # 1.0 if the limiter ran out of stroke under load
    "timed_out",           # 1.0 if t_max was reached before both bodies stopped
    "t_stop_s",            # time when both bodies stopped moving down [s]
    "exposed_length_m",    # L_body - depth [m]
    "payload_pulse_s",     # time the payload deceleration stays above half its peak [s]
    "diverged",            # 1.0 if the state became NaN/inf or ran away
    "energy_residual",     # (E_in - E_out) / E_in of the work balance [-]
    "n_steps",             # RK23 steps taken, both passes where there are two [-]
    "max_step_error_m",    # largest embedded (2nd vs 3rd order) depth error of a step [m]
    "dt_min_s",            # smallest step taken [s]
    "dt_max_s",            # largest step taken [s]
    "n_rejected",          # steps the step control rejected and retried [-]
    "tolerance_missed",    # 1.0 if a step at the floor size (or a second pass) missed them
)
(O_DEPTH, O_PAYLOAD_G, O_NOSE_G, O_CRUSH, O_BOTTOMED, O_TIMED_OUT, O_T_STOP, O_EXPOSED,
 O_PULSE, O_DIVERGED, O_ENERGY, O_NSTEPS, O_STEP_ERR, O_DT_MIN, O_DT_MAX, O_NREJ,
 O_TOL_MISSED) = range(len(OUTPUTS))
N_OUTPUTS = len(OUTPUTS)

# ---- trace channels (recorded for the impacts asked for only) -------------------
TRACE = tuple((q.name if q.name != "time" else "t_s", q.units, q.long_name)
              for q in TRACE_CHANNELS)
"""``(name, units, long_name)`` of each trace column (column 0 is the time)."""
N_TRACE = len(TRACE)

G0 = G0_MPS2  # the unit of every peak-g output [m s-2]

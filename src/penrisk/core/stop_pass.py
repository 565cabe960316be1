"""The step control's second pass for a payload pressed softly onto its hard stop.

A payload pressed onto its hard stop, or only just reaching it, when the stroke runs out
after a long crush sets its peak there on the stop's stiffness: the drift ``dc`` of the
limiter's compression since the impact moves that peak by ``k_stop dc`` (0.82 kN per
micrometre on the Micro Mars Lander, 3.3 % of its crush force), an error no step's
embedded estimate sees.  After the step control's pass, an impact whose peak a bound of
that drift does not hold to ``peak_rel_tol`` is run again from its start, at the depth
tolerance that brings the bound within it (docs/model/numerics.md, "A second pass for a
payload pressed onto its stop").  The vertical kernel (:func:`penrisk.core.kernel.run_batch`,
``run_serial``) and the planar model (:func:`penrisk.planar.run_planar_rows`) take the same
pass, on their own output columns.

Plain NumPy on whole batches: it runs once per batch, after the compiled pass, on each
row's own inputs and outputs only, so a campaign stays reproducible whatever its batches,
threads or workers.
"""

from __future__ import annotations

import numpy as np

from penrisk.core.layout import G0

STOP_DRIFT_PER_TOL = 0.05
"""A bound of the drift of the limiter's compression over an impact under step control,
as a share of its ``depth_tol_m``.  Over the Mars campaign's first 10^6 samples at 1e-4 m
and 1 %, the worst payload peaks on the stop missed by up to 8.4 % with one pass, a drift
of 2.5 micrometres, 0.025 tolerances; the bound is twice that."""

STOP_RERUN_SHARE = 0.5
"""The second pass runs at the depth tolerance that brings the bound to this share of
``peak_rel_tol``."""

STOP_RERUN_FLOOR = 1e-2
"""The second pass's depth tolerance is at least this share of the first's (a stop so stiff
that it asks for less is run at it, and flagged ``tolerance_missed`` if the bound then
still misses): on the Micro Mars Lander at 1e-4 m and 1 % the deepest cut is to 0.03."""


def peak_error_bound(k_stop_Npm, payload_mass_kg, depth_tol_m, payload_peak_g):
    """The bound of a payload peak's relative error from the compression's drift,
    ``k_stop STOP_DRIFT_PER_TOL depth_tol / F_peak`` [-], with ``F_peak`` the peak's force
    ``payload_peak_g m_pl g0`` [N] (arrays of one value per impact)."""
    peak_force = payload_peak_g * payload_mass_kg * G0
    with np.errstate(divide="ignore", invalid="ignore"):
        return k_stop_Npm * (STOP_DRIFT_PER_TOL * depth_tol_m) / peak_force


def second_pass_rows(depth_tol_m, peak_rel_tol, bound, bottomed, diverged, timed_out):
    """The indices of the impacts that take the second pass: under step control, bottomed,
    neither diverged nor timed out (a second pass would cost what the first did, and give
    nothing), and whose drift bound (:func:`peak_error_bound`) exceeds ``peak_rel_tol``.
    A hard contact's peak is set by the speed the payload meets the stop at, whose error
    the steps' estimates hold: with one pass its peak was within 0.35 % whatever the
    bound says, and the bound picks it only at a loose tolerance."""
    picked = ((depth_tol_m > 0.0) & (bottomed == 1.0) & (diverged == 0.0)
              & (timed_out == 0.0) & (bound > peak_rel_tol))
    return np.flatnonzero(picked)


def tightened_tolerance(depth_tol_m, peak_rel_tol, bound):
    """The second pass's depth tolerance [m]: the one that brings the bound to
    :data:`STOP_RERUN_SHARE` of ``peak_rel_tol``, and at least :data:`STOP_RERUN_FLOOR` of
    ``depth_tol_m``.  It does not depend on ``depth_tol_m`` above the floor: the peak's
    accuracy asks for that drift whatever the depth's did."""
    factor = STOP_RERUN_SHARE * peak_rel_tol / bound
    factor = np.where(np.isfinite(factor), factor, STOP_RERUN_FLOOR)
    return depth_tol_m * np.clip(factor, STOP_RERUN_FLOOR, 1.0)


def take_second_pass(inputs, out, in_cols, out_cols, rerun):
    """The second pass over a batch whose first pass left its outputs in ``out``.

    ``inputs``: the batch's input rows (a kernel's rows, planar parameter vectors), with
    ``in_cols = (depth_tol, peak_tol, k_stop, payload_mass)`` their columns; ``out_cols =
    (payload_peak_g, bottomed, diverged, timed_out, n_steps, n_rejected, dt_min, dt_max,
    tolerance_missed)`` the columns of ``out``.  ``rerun(tight, again, redo)`` runs the
    rows ``tight`` (copies of ``inputs[again]`` at the tightened depth tolerance) into
    ``redo``.  Returns ``(again, tight)``; ``out`` holds the merged results."""
    depth_tol, peak_tol, k_stop, mass = in_cols
    peak, bottomed, diverged, timed_out = out_cols[:4]
    bound = peak_error_bound(inputs[:, k_stop], inputs[:, mass], inputs[:, depth_tol],
                             out[:, peak])
    again = second_pass_rows(inputs[:, depth_tol], inputs[:, peak_tol], bound,
                             out[:, bottomed], out[:, diverged], out[:, timed_out])
    tight = np.ascontiguousarray(inputs[again])
    if not again.size:
        return again, tight
    tight[:, depth_tol] = tightened_tolerance(tight[:, depth_tol], tight[:, peak_tol],
                                              bound[again])
    redo = np.full((again.size, out.shape[1]), np.nan)
    rerun(tight, again, redo)
    # the bound on the second pass's own peak, at its own tolerance
    bound_after = peak_error_bound(tight[:, k_stop], tight[:, mass], tight[:, depth_tol],
                                   redo[:, peak])
    still = (redo[:, bottomed] == 1.0) & (bound_after > tight[:, peak_tol])
    merge_second_pass(out, again, redo, still, out_cols[4:])
    return again, tight


def merge_second_pass(out, again, redo, still_missed, cols):
    """Put the second pass's outputs ``redo`` of the impacts ``again`` into ``out``.

    ``cols = (n_steps, n_rejected, dt_min, dt_max, tolerance_missed)``, the columns of
    the caller's output layout: the steps and retries count both passes (what the impact
    cost); the smallest and largest step are those of both; ``tolerance_missed`` is set
    also where ``still_missed`` (the bound, on the second pass's peak, still over the peak
    tolerance).  The rest is the second pass's own.  ``redo`` starts as NaN: an impact the
    second pass did not run (its row outside what the compiled pass takes) keeps its
    first pass's outputs, flagged."""
    n_steps, n_rejected, dt_min, dt_max, missed = cols
    first = out[again]
    ran = np.isfinite(redo[:, n_steps])
    redo[~ran] = first[~ran]
    redo[ran, n_steps] += first[ran, n_steps]
    redo[ran, n_rejected] += first[ran, n_rejected]
    redo[ran, dt_min] = np.minimum(redo[ran, dt_min], first[ran, dt_min])
    redo[ran, dt_max] = np.maximum(redo[ran, dt_max], first[ran, dt_max])
    redo[still_missed | ~ran, missed] = 1.0
    out[again] = redo

"""Measured against predicted: run the model on every test of a campaign and compare.

This is where a user first sees where the model fails.  Plain Python over xarray, for a
notebook as much as for ``penrisk compare``:

>>> from penrisk.compare import compare_drop_tests
>>> from penrisk.plotting import plot_compare
>>> from penrisk.measurements import shipped_drop_tests_path
>>> result = compare_drop_tests(shipped_drop_tests_path("paper-table5"))
>>> print(result.table())
>>> result.rmse["depth_m"]          # [m]
>>> result.dataset["residual_depth_m"].sel(test_id="T03")
>>> fig = plot_compare(result)            # a matplotlib Figure

Conventions
-----------
- Residual = predicted - measured, in the units of the campaign's ``tests.csv`` columns:
  ``depth_m`` [m], ``payload_peak_g`` and ``nose_peak_g`` [g0], ``crush_mm`` [mm].
- The predicted depth is the deepest point of the nose tip (docs/model/baseline.md §4.4); measured
  depths are taken at rest, after the soil's elastic spring-back of a few mm.  The
  comparison shows that difference; it does not correct for it.
- A test whose prediction diverged or timed out is flagged and left out of every RMSE.
- Time series: the predicted trace is linearly interpolated onto each test's measured
  ``series_t_s``.  Before impact (``t < 0``) there is no prediction (NaN); after the
  predicted stop the bodies are at rest, so the last recorded state is held.  A measured
  grid on the kernel's own record times (multiples of ``dt_s``) is matched exactly.
- Young's empirical depth (:func:`penrisk.empirical.young.young_depth_m`) is shown where
  the test's soil has an ``S_number``: total mass ``m_prim + m_payload``, the body diameter,
  ``v0``, ``S`` and the nose length (ogive nose).  It is an independent cross-check, not
  part of any RMSE of the model.
"""

from penrisk.compare.predict import (
    FLAGS,
    FROM_KERNEL,
    LONG_NAMES,
    QUANTITIES,
    SERIES_QUANTITIES,
    SIGMA_LIMIT,
    TRACE_CHANNEL,
    UNITS,
    predict_drop_tests,
)
from penrisk.compare.result import CompareResult, compare_drop_tests, write_json

__all__ = ["compare_drop_tests", "predict_drop_tests", "CompareResult", "write_json",
           "QUANTITIES", "SERIES_QUANTITIES", "UNITS", "LONG_NAMES", "FROM_KERNEL",
           "TRACE_CHANNEL", "FLAGS", "SIGMA_LIMIT"]

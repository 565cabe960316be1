"""
The model against the paper's drop tests
========================================

penrisk ships the reference paper's Table 5 as a drop-test set, ``paper-table5``: 15 lab
drops of the test penetrator into WF 34 quartz sand and Syar, some of them onto stones.
:func:`~penrisk.compare.result.compare_drop_tests` runs the model on every test in one kernel call
and sets prediction against measurement (see :doc:`/model/calibration` for fitting the
soil coefficients instead of using the presets' first guesses).
"""

# %%
# Compare
# -------
from penrisk.compare import compare_drop_tests
from penrisk.measurements import shipped_drop_tests_path

result = compare_drop_tests(shipped_drop_tests_path("paper-table5"))
print(result.table())

# %%
# The root-mean-square errors, in the units of the drop-test columns (depth in m, peaks
# in g0, crush in mm):
for quantity, rmse in result.rmse.items():
    print(f"{quantity:>16}: {rmse:.4g}")

# %%
# Draw it
# -------
# Measured against predicted per quantity, with the 1:1 line, and the depth residual
# against the impact velocity.
from penrisk.plotting.compare import plot_compare

fig = plot_compare(result)

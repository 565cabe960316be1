"""Independent reference implementations of the baseline model, for cross-checking the kernel.

:mod:`penrisk.reference.scipy_model` solves the docs/model/baseline.md baseline with
:func:`scipy.integrate.solve_ivp` (adaptive steps, events for the stop and the turning
points). It is written from docs/model/baseline.md alone, not from ``penrisk.core``, so that agreement
between the two is evidence, not an echo.
"""

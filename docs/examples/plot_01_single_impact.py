"""
One impact and its time series
==============================

The test penetrator of the reference paper (33.2 kg primary structure, 22.2 kg payload on
a 6.24 kN load limiter) dropped from 4.7 m onto WF 34 quartz sand, 9.6 m/s at impact: the
paper's tests #3 and #4, which went 0.60-0.62 m deep with about 13 g on the payload.
"""

# %%
# Simulate it
# -----------
# :func:`penrisk.simulate <penrisk.simulate.simulate>` integrates one
# :class:`penrisk.Impact <penrisk.parameters.Impact>` with the baseline model
# (:doc:`/model/baseline`) and keeps its time series as an ``xarray.Dataset``.
import penrisk
from penrisk.presets import LAB, WF34

result = penrisk.simulate(penrisk.Impact(LAB, WF34, v0_mps=9.6))
print(result.summary())

# %%
# The trace holds the state (``z_m``, ``v_mps``, ``y_m``, ``u_mps``), every force term
# and the two accelerometer signals, each with its units.
trace = result.trace
print(list(trace.data_vars))
print(f"{trace.sizes['time']} records over {float(trace.time[-1]) * 1e3:.0f} ms")

# %%
# Draw it
# -------
# :func:`penrisk.plotting.impact.plot_impact` returns a matplotlib Figure (and writes a
# PNG only when given a path): the depths, the velocities, the forces and the
# accelerometers on one time axis.  The drag dominates the first milliseconds, the
# bearing takes over as the probe slows down, and the shaft friction reverses at the
# deepest point.  The payload rings on the limiter's elastic stiffness all the way down:
# nothing in the model damps it, so its peak (15 g) stands above the nose's.
from penrisk.plotting.impact import plot_impact

fig = plot_impact(result, title="lab probe, WF 34, 9.6 m/s")

# %%
# A faster impact crushes the limiter
# -----------------------------------
# The Micro Mars Lander (20 kg + 10 kg on a 24.5 kN limiter, Mars gravity) at 50 m/s on
# the DEM Mars soil: the payload deceleration is held at the limiter's plateau of about
# 250 g while the limiter crushes.
from penrisk.presets import MARS_DEM, MML

mars = penrisk.simulate(penrisk.Impact(MML, MARS_DEM, v0_mps=50.0))
print(mars.summary())
fig_mars = plot_impact(mars, title="Micro Mars Lander, DEM Mars soil, 50 m/s")

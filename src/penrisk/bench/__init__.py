"""``penrisk bench``: the kernel measured against the alternatives, on the same model.

- :mod:`penrisk.bench.numpy_rk23`: the baseline model as plain NumPy, vectorised over
  impacts (the array-programming alternative);
- :mod:`penrisk.bench.c_reference`: the same model and step loop in plain C, compiled with
  ``-O3`` at bench time (the speed a compiled loop can reach on this machine);
- :mod:`penrisk.bench.run`: :func:`run_bench`, every measurement of issue 5, as a dict.

The kernel itself is always obtained through ``penrisk.BASELINE.kernel`` (the compiled
module that every model variant goes through), never imported directly.
"""

from __future__ import annotations

__all__ = ["run_bench"]


def run_bench(quick: bool = False, **kwargs) -> dict:
    """See :func:`penrisk.bench.run.run_bench` (imported lazily: numba starts on first use)."""
    from penrisk.bench.run import run_bench as _run_bench

    return _run_bench(quick, **kwargs)

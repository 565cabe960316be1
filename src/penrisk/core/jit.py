"""The one jit decorator of penrisk's compiled code.

``error_model="numpy"``: a float division by zero gives inf/NaN instead of numba's default
check-and-raise.  That check is what kept the step function ``_derivs`` from being inlined
(every stage became an indirect call, and effects with a division cost 3x their
arithmetic); inputs are validated before the kernel runs and the kernel flags a NaN state
as ``diverged``, so nothing relies on the exception.  ``cache=True``: compiled once, then
loaded from disk.
"""

from numba import njit

OPTIONS = {"cache": True, "error_model": "numpy"}


def jit(function=None, **overrides):
    """``numba.njit`` with penrisk's options; use as ``@jit`` or ``@jit(parallel=True)``."""
    options = {**OPTIONS, **overrides}
    if function is None:
        return lambda f: njit(**options)(f)
    return njit(**options)(function)

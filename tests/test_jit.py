"""penrisk.core.jit: the lane loops compile to SIMD code on every x86 CPU, quietly.

LLVM's loop vectoriser chooses by a cost table per CPU; on AVX2 CPUs it left the lane loop
under step control scalar (twice the time a step, and no error anywhere to say so), while
an AVX-512 CPU vectorised the same source.  penrisk therefore forces the width while its
functions compile (:func:`penrisk.core.jit.forced_vector_width`).  These tests read the
machine code, so they hold on any machine, busy or not; the bench shows the time.
"""

import os
import platform
import re

import numpy as np
import pytest

import penrisk
from penrisk.core import jit as J
from penrisk.core.kernel import LANES

X86 = platform.machine().lower() in ("x86_64", "amd64")
YMM_OP = re.compile(r"\bv\w+pd\s+[^\n]*%ymm")


def _ymm_ops(function, *args):
    """Packed double operations on 256-bit registers in ``function``'s machine code,
    compiled afresh through penrisk's ``jit`` (uncached) for ``args``."""
    fresh = J.jit(function.py_func, cache=False)
    fresh(*args)
    return len(YMM_OP.findall(fresh.inspect_asm(fresh.signatures[0])))


@pytest.mark.skipif(not X86, reason="reads x86 machine code")
def test_the_lane_loop_under_step_control_is_vector_code(capfd):
    kernel = penrisk.BASELINE.kernel
    n = 4096 * LANES  # room for every slot of S, C and R: the loop only reads and writes them
    state, const, rows, pulse = np.zeros(n), np.ones(n), np.zeros(n), np.zeros((LANES, 64))
    ops = _ymm_ops(kernel._lanes_advance_adaptive_weighted, state, const, rows, pulse)
    # Scalar, the loop has none; vectorised (4 lanes an instruction), about a thousand.
    assert ops > 200, f"the adaptive lane loop went scalar ({ops} packed ymm operations)"
    # LLVM's remarks on the loops that a forced width cannot vectorise stay off stderr.
    assert "loop not vectorized" not in capfd.readouterr().err


def test_a_compile_keeps_what_else_went_to_stderr(capfd):
    with J.forced_vector_width():
        with J.forced_vector_width():  # nested compiles: the callees of a function
            os.write(2, b"remark: <unknown>:0:0: loop not vectorized: Loop contains an "
                        b"unsupported switch\n")
        os.write(2, b"a warning of numba's, kept\n")
        assert J._forcing == 1
    assert J._forcing == 0
    err = capfd.readouterr().err
    assert err == "a warning of numba's, kept\n"

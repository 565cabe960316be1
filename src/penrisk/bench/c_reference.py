"""The plain-C yardstick: ``c_loop.c`` compiled at bench time and called through ctypes.

:func:`load` compiles ``c_loop.c`` (a port of the kernel for the baseline model, one
impact at a time in a loop over impacts) with ``cc -O3 -march=native -shared
-fPIC`` into a temporary directory, with the row layout of :mod:`penrisk.core.layout`
passed as ``-D`` macros, and loads it.  Where the machine has no C compiler, or the
compile fails, it returns ``None`` and says why in :data:`CLoop.reason` terms: the
benchmark then skips the C comparison and reports that it did.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from penrisk.core import layout as L

SOURCE = Path(__file__).with_name("c_loop.c")
CFLAGS = ("-O3", "-march=native", "-shared", "-fPIC")


def layout_macros() -> list[str]:
    """``-D`` flags naming every input and output column the C code reads or writes."""
    names = ["V0", "GRAV", "M_PRIM", "M_PL", "HAS_LL", "F_LIM", "K_LL", "STROKE", "K_STOP",
             "GUARD", "DIAM", "L_BODY", "RHO", "E_SOIL", "NU", "MU", "K0", "CD", "CMS", "DT"]
    if hasattr(L, "ROCK_D"):
        names += ["ROCK_D", "ROCK_M", "ROCK_BLUNT"]
    outs = ["O_DEPTH", "O_PAYLOAD_G", "O_NOSE_G", "O_CRUSH", "O_BOTTOMED", "O_TIMED_OUT",
            "O_T_STOP", "O_EXPOSED", "O_PULSE", "O_DIVERGED", "O_ENERGY", "O_NSTEPS",
            "O_STEP_ERR"]
    flags = [f"-DC_{n}={getattr(L, n)}" for n in names + outs]
    flags.append(f"-DC_N_OUTPUTS={L.N_OUTPUTS}")
    flags.append(f"-DC_N_INPUTS={L.N_INPUTS}")
    return flags


@dataclass
class CLoop:
    """A loaded C loop, or the reason there is none."""

    run_rows_fn: object | None
    compiler: str | None
    command: str
    reason: str = ""

    @property
    def available(self) -> bool:
        return self.run_rows_fn is not None

    def run_rows(self, rows: np.ndarray, t_max: float = 2.0) -> np.ndarray:
        """Integrate ``rows`` on one thread; returns the ``(n, N_OUTPUTS)`` output array."""
        if self.run_rows_fn is None:
            raise RuntimeError(f"no C loop: {self.reason}")
        rows = np.ascontiguousarray(rows, dtype=np.float64)
        out = np.empty((rows.shape[0], L.N_OUTPUTS))
        self.run_rows_fn(rows.ctypes.data, rows.shape[0], rows.shape[1], float(t_max),
                         out.ctypes.data)
        return out


_CACHE: dict[str, CLoop] = {}


def find_compiler() -> str | None:
    """The C compiler to use: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on the PATH."""
    for cand in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cand and shutil.which(cand):
            return shutil.which(cand)
    return None


VARIANTS = {"baseline": [], "depth_hardening": ["-DC_DEPTH_HARDENING"]}


def load(variant: str = "baseline") -> CLoop:
    """Compile (once per process and source) and load the C loop.

    ``variant``: ``"baseline"`` (docs/model/baseline.md) or ``"depth_hardening"`` (the baseline with that
    effect, its parameter ``h`` in the row's first effect column).
    """
    flags = [*CFLAGS, *layout_macros(), *VARIANTS[variant]]
    cc = find_compiler()
    src = SOURCE.read_bytes()
    key = hashlib.sha256(src + " ".join(flags).encode() + str(cc).encode()).hexdigest()[:16]
    if key in _CACHE:
        return _CACHE[key]
    command = f"{cc or 'cc'} {' '.join([*CFLAGS, *VARIANTS[variant]])} c_loop.c -lm"
    if cc is None:
        loop = CLoop(None, None, command, "no C compiler found (tried $CC, cc, gcc, clang)")
        _CACHE[key] = loop
        return loop
    tmp = Path(tempfile.mkdtemp(prefix="penrisk-bench-c-"))
    lib = tmp / f"c_loop_{key}.so"
    try:
        proc = subprocess.run([cc, *flags, str(SOURCE), "-o", str(lib), "-lm"],
                              capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.SubprocessError) as exc:
        loop = CLoop(None, cc, command, f"compiler {cc} failed to run: {exc}")
    else:
        if proc.returncode != 0:
            loop = CLoop(None, cc, command,
                         f"compile failed ({cc}): {(proc.stderr or proc.stdout).strip()[:500]}")
        else:
            dll = ctypes.CDLL(str(lib))
            fn = dll.penrisk_c_run_rows
            fn.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_long, ctypes.c_double,
                           ctypes.c_void_p]
            fn.restype = None
            loop = CLoop(fn, cc, command)
            loop._dll = dll  # keep the library loaded
    _CACHE[key] = loop
    return loop

"""Small helpers shared across penrisk."""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from pathlib import Path


def did_you_mean(name: str, choices: Iterable[str]) -> str:
    """``" (did you mean 'x'?)"`` for the closest of ``choices``, or ``""``."""
    close = difflib.get_close_matches(str(name), list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def read_toml(path: str | Path, error: type[Exception], what: str = "file") -> dict:
    """Parse a TOML file; a missing file or bad TOML raises ``error`` naming the path."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python < 3.11
        import tomli as tomllib
    path = Path(path)
    if not path.is_file():
        raise error(f"{what} {path} does not exist")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{path}: not valid TOML: {exc}") from None


def fmt_g(x, signed: bool = False) -> str:
    """A number in 4 significant digits for a table (``-`` for None or a non-finite)."""
    import math

    import numpy as np

    if x is None or not isinstance(x, (int, float, np.floating)) or not math.isfinite(x):
        return "-"
    return f"{x:+.4g}" if signed else f"{x:.4g}"

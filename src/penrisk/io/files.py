"""Atomic writes: a result file either appears whole or not at all.

Every fault on the way out is an :class:`~penrisk.errors.OutputError` naming the path:
:func:`check_writable` finds a missing or read-only directory, or a directory in the way,
before any work; :func:`atomic_path` turns a failed write (a full disk, ...) into one and
leaves no temporary file behind.  An output named ``-`` (``--json -``) is standard output
(:func:`write_text_atomic`, :func:`write_json`); inside :func:`stdout_for_data` everything
else printed goes to standard error, so standard output holds only the data.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import sys
from pathlib import Path

from penrisk.errors import OutputError

STDOUT = "-"
"""The output name that means standard output (``--json -``)."""

_REASONS = {
    errno.ENOSPC: "no space left on device (the disk is full)",
    getattr(errno, "EDQUOT", -1): "disk quota exceeded",
    errno.EROFS: "read-only file system",
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
    errno.EISDIR: "it is a directory",
    errno.ENOTDIR: "a part of the path is not a directory",
    errno.ENOENT: "its directory does not exist (any more)",
}


def is_stdout(path) -> bool:
    """Whether ``path`` names standard output (``-``)."""
    return path is not None and str(path) == STDOUT


def output_error(path, exc: OSError, hint: str = "") -> OutputError:
    """An :class:`OutputError` for a failed write of ``path``: what the system said, in words."""
    reason = _REASONS.get(exc.errno) or exc.strerror or str(exc) or type(exc).__name__
    return OutputError(f"cannot write {path}: {reason}" + (f"; {hint}" if hint else ""))


def _writable_dir(d: Path) -> bool:
    return os.access(d, os.W_OK | os.X_OK)


def check_writable(path, what: str = "", overwrite: bool = False, *, directory: bool = False,
                   stdout_ok: bool = False) -> None:
    """Refuse an output that cannot be written, before any work; creates nothing.

    Parameters
    ----------
    path : str or path-like, optional
        The output (None: not asked for, nothing to check).
    what : str
        How the user named it, for the message (``"--json"``, ``"-o"``, ``"the result"``).
    overwrite : bool
        Whether an existing file there may be replaced (False: refused, naming
        ``--overwrite``); a directory in the way is refused either way.
    directory : bool
        The output is a directory (created if missing), not a file.
    stdout_ok : bool
        ``-`` means standard output (nothing to check).

    Raises
    ------
    penrisk.errors.OutputError
        naming the path: its directory does not exist or is read-only, a directory is where
        the file would go (or a file where the directory would), or the file exists and
        ``overwrite`` is False
    """
    if path is None or (stdout_ok and is_stdout(path)):
        return
    p = Path(path)
    label = f"{what} {path}" if what else str(path)
    if directory:
        if p.exists():
            if not p.is_dir():
                raise OutputError(f"cannot write {label}: {p} is a file, not a directory")
            if not _writable_dir(p):
                raise OutputError(f"cannot write {label}: directory {p} is read-only "
                                  "(no permission to write there)")
            return
    elif p.is_dir():
        raise OutputError(f"cannot write {label}: {p} is a directory; give a file name"
                          + (" (--overwrite replaces a file, never a directory)"
                             if overwrite else ""))
    elif not overwrite and (p.exists() or p.is_symlink()):
        raise OutputError(f"cannot write {label}: {p} exists; pass --overwrite to replace it")
    parent = Path(os.path.abspath(p)).parent
    if not parent.exists():
        raise OutputError(f"cannot write {label}: directory {parent} does not exist")
    if not parent.is_dir():
        raise OutputError(f"cannot write {label}: {parent} is not a directory")
    if not _writable_dir(parent):
        raise OutputError(f"cannot write {label}: directory {parent} is read-only "
                          "(no permission to write there)")


@contextlib.contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary path beside ``path``; move it into place only on success.

    A write that fails (a full disk, a directory that went away, ...) raises
    :class:`~penrisk.errors.OutputError` naming ``path``; the temporary file is removed
    whatever happens.
    """
    path = Path(path)
    check_writable(path, overwrite=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        raise output_error(path, exc) from exc
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


_DATA_STDOUT: list = []


@contextlib.contextmanager
def stdout_for_data():
    """Keep standard output for data (``--json -``): inside, whatever is printed goes to
    standard error, and an output named ``-`` goes to the standard output of the entry."""
    _DATA_STDOUT.append(sys.stdout)
    try:
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        _DATA_STDOUT.pop()


def _write_stdout(text: str) -> None:
    out = _DATA_STDOUT[-1] if _DATA_STDOUT else sys.stdout
    out.write(text)
    out.flush()


def json_safe(obj):
    """``obj`` with numpy scalars and arrays as Python values and NaN/inf as None."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if hasattr(obj, "tolist") and getattr(obj, "ndim", 0) > 0:  # numpy arrays
        return json_safe(obj.tolist())
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if hasattr(obj, "item") and callable(obj.item):  # numpy scalars
        return json_safe(obj.item())
    return obj


def write_text_atomic(text: str, path: str | Path) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same directory
    (``-``: to standard output)."""
    if is_stdout(path):
        _write_stdout(text)
        return Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_json(obj, path: str | Path) -> None:
    """JSON with NaN/inf written as null (valid JSON), atomically (``-``: to standard output)."""
    text = json.dumps(json_safe(obj), indent=2) + "\n"
    if is_stdout(path):
        _write_stdout(text)
        return
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_netcdf(ds, path: str | Path) -> None:
    """An xarray Dataset as netCDF4 through h5netcdf, atomically."""
    with atomic_path(path) as tmp:
        ds.to_netcdf(tmp, engine="h5netcdf")


def unreadable_part(path: str | Path) -> str | None:
    """What of the HDF5 (netCDF4) file at ``path`` does not read back, in words, or None
    when every variable reads whole.  Random bytes in a file usually break a checksum or
    a compressed chunk; this reads every variable, chunk by chunk, to find that."""
    import h5py

    problems = []
    try:
        with h5py.File(path, "r") as f:
            names = []
            f.visititems(lambda name, obj: names.append(name)
                         if isinstance(obj, h5py.Dataset) else None)
            dict(f.attrs)
            for name in names:
                try:
                    ds = f[name]
                    dict(ds.attrs)
                    if ds.shape is None or ds.size == 0:  # nothing stored
                        continue
                    if ds.ndim == 0:
                        ds[()]
                        continue
                    row_bytes = ds.dtype.itemsize * (ds.size // ds.shape[0])
                    rows = max(1, (8 << 20) // max(1, row_bytes))  # about 8 MiB a read
                    for i0 in range(0, ds.shape[0], rows):
                        ds[i0:i0 + rows]
                except Exception as exc:  # h5py raises OSError, KeyError, TypeError, ...
                    problems.append(f"variable {name}: {type(exc).__name__}: {exc}")
                    if len(problems) >= 3:
                        break
    except Exception as exc:
        return f"{type(exc).__name__}: {exc}"
    return "; ".join(problems) or None

"""User-defined effects: ``@penrisk.effect`` in a file of the user's own::

    @penrisk.effect(name="duricrust", params={"F0": (500.0, 0.0, 5e4), "h": (0.05, 0.005, 0.5)})
    def duricrust(z, v, theta):
        return theta[0] * math.exp(-z / theta[1]) if v > 0.0 else 0.0

The function gets the depth ``z`` [m], the primary's velocity ``v`` [m/s] and its
parameters ``theta`` in the declared order, and returns a force [N] added to the soil force
(positive resists downward motion).
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import os
import sys
from pathlib import Path

from penrisk.core.jit import jit, lane_inline

from penrisk.effects.effect import Effect, EffectError
from penrisk.effects.registry import register


def effect(name: str, params: dict | None = None, reference: str = ""):
    """Declare a user effect: an extra soil force ``f(z, v, theta) -> F [N]``.

    Parameters
    ----------
    name : the name that switches it on and prefixes its parameters in results
    params : ``{parameter: (initial, lower, upper)}``; every parameter needs bounds
    reference : where the physics comes from, shown with the results
    """
    if not isinstance(name, str) or not name.isidentifier():
        raise EffectError(f"effect name {name!r} must be a Python identifier (letters, digits, _)")
    params = dict(params or {})

    def decorate(function):
        code = getattr(function, "__code__", None)
        source_file = code.co_filename if code is not None else None
        if not _is_user_file(source_file):
            # The generated kernel imports a user effect from its file's text; a function
            # typed into a REPL or a notebook cell has no file to import it from.
            raise EffectError(f"effect {name!r}: a user effect must be defined in a .py file of "
                              f"its own (here: {source_file or 'no file'}); write it to a file "
                              "and load that with --effect-file FILE or "
                              "penrisk.effects.user.load_effects_file(FILE)")
        return register(Effect(name=name, hooks={"extra_force": function},
                               params=params, reference=reference, signature="zvt",
                               source_file=source_file))

    return decorate


def _is_user_file(path) -> bool:
    """A real file outside penrisk's own package (a user may keep files under any
    directory, one named ``penrisk`` included)."""
    if path is None or not Path(path).is_file():
        return False
    package = Path(__file__).resolve().parents[1]
    return not Path(path).resolve().is_relative_to(package)


def load_effects_file(path: str | Path) -> list[Effect]:
    """Import a user's effect file and return the effects it declares, compile-checked."""
    path = Path(path).resolve()
    if not path.is_file():
        raise EffectError(f"effect file {path} does not exist")
    if path.suffix != ".py":
        raise EffectError(f"effect file {path} is not a Python file: an effect file is a .py "
                          "file declaring @penrisk.effect functions (a calibrated model "
                          "file .toml goes to --model)")
    module = _import_file(path)
    # Only the user effects this file declares: a shipped Effect it imports is not its own.
    effects = [v for v in vars(module).values()
               if isinstance(v, Effect) and v.signature == "zvt" and v.source_file is not None]
    if not effects:
        raise EffectError(f"effect file {path} declares no effect: decorate a function with "
                          "@penrisk.effect(name=..., params={...})")
    for e in effects:
        _check_compiles(e, path)
    return effects


def content_addressed_copy(text: str, filename: str) -> Path:
    """A copy of an effect file's ``text`` in penrisk's cache, at a path named by its hash.

    Generated kernels import user effects from here rather than from where the user keeps
    the file: the same text then gives the same kernel source wherever the file lies (a
    moved file, a fresh temporary directory), and numba's disk cache is hit instead of
    compiling the variant again."""
    from penrisk.effects.registry import cache_dir
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    p = cache_dir().parent / "effect_files" / digest / filename
    if not p.is_file():
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, p)  # atomic: concurrent workers never import half a file
    return p


def effect_from_source(path: str, text: str, name: str) -> Effect:
    """Effect ``name`` of the user file ``path`` whose text is ``text``.

    Where ``path`` holds that text (the same machine), the file itself is loaded; else (a
    dask worker elsewhere, or a file edited since) the text is written once into penrisk's
    cache under its hash and loaded from there, so the effect is always the one that was
    sent."""
    p = Path(path)
    if not (p.is_file() and p.read_text() == text):
        p = content_addressed_copy(text, Path(path).name)
    for e in load_effects_file(p):
        if e.name == name:
            return e
    raise EffectError(f"effect file {path} no longer declares an effect named {name!r}")


def load_effect_function(path: str, name: str):
    """The jitted function of effect ``name`` in ``path`` (used by generated kernels)."""
    module = _import_file(Path(path))
    for v in vars(module).values():
        if isinstance(v, Effect) and v.name == name:
            return jit(cache=False, inline=lane_inline)(v.hooks["extra_force"])
    raise EffectError(f"effect file {path} has no effect named {name!r}")


def _import_file(path: Path):
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:12]
    modname = f"penrisk_user_effects_{path.stem}_{digest}"
    if modname in sys.modules:
        return sys.modules[modname]
    spec = importlib.util.spec_from_file_location(modname, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[modname] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[modname]
        raise EffectError(f"effect file {path} failed to import: {type(exc).__name__}: {exc}") from exc
    return module


def numba_error_summary(exc: BaseException, path: Path) -> str:
    """numba's complaint in a line or two: what it could not type, and where in the user's
    file (``path``, line N: the source line), without its pipeline stages and colours."""
    import re

    text = re.sub(r"\x1b\[[0-9;]*m", "", str(exc))
    lines = [ln.rstrip() for ln in text.splitlines()]
    what = next((ln.strip() for ln in lines if ln.strip() and not ln.startswith(
        ("Failed in", "During:", "File ")) and "<source elided>" not in ln), "")
    where = ""
    for k, ln in enumerate(lines):
        m = re.match(r'\s*File "(.*)", line (\d+)', ln)
        if m:
            line_no = int(m.group(2))
            try:
                code = Path(path).read_text().splitlines()[line_no - 1].strip()
            except (OSError, IndexError):
                code = ""
            where = f" at {path}, line {line_no}" + (f": {code}" if code else "")
            break
    return f"numba said: {what or lines[0]}{where}"


def _check_compiles(e: Effect, path: Path) -> None:
    """Compile the effect alone and call it once, so errors name the user's function."""

    theta = tuple(float(b[0]) for b in e.params.values())  # as the kernel passes it
    try:
        value = jit(cache=False, inline=lane_inline)(e.hooks["extra_force"])(0.1, 1.0, theta)
    except Exception as exc:
        raise EffectError(
            f"effect {e.name!r} in {path} does not compile with numba: it must be a plain "
            f"function of floats (z, v) and a tuple of floats theta, using math/numpy only, "
            f"and return a float. {numba_error_summary(exc, path)}") from exc
    if not isinstance(value, float) or not math.isfinite(value):
        raise EffectError(f"effect {e.name!r} in {path} returned {value!r} at z=0.1 m, v=1 m/s "
                          "with its initial parameters: it must return a finite force [N]")

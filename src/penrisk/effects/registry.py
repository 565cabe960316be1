"""Physical effects as named, switchable model terms, and the model variants they compile to.

An :class:`Effect` is one documented term (PySDM style: a named option with its paper),
plugged into one hook of the kernel (see :mod:`penrisk.core.hooks` for the hooks and
their signatures).  A :class:`Model` is a choice of effects; ``Model()`` is the baseline of
docs/model/baseline.md with every effect neglected.  Each distinct choice is compiled once: the kernel
source is copied into a generated module whose hook block composes the chosen effects, and
that module is cached on disk by numba like any other, under a name that hashes everything
it depends on, so a second start loads machine code instead of compiling.
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

from penrisk._util import did_you_mean
from penrisk.effects.effect import HOOKS, Effect, EffectError
from penrisk.effects.library import LIBRARY

__all__ = ["Effect", "EffectError", "HOOKS", "LIBRARY", "Model", "BASELINE", "get_effect",
           "known_effects", "register", "cache_dir"]

_BLOCK_START = "# >>> effect hooks"
_BLOCK_END = "# <<< effect hooks"

# User effects, by name, as files declare them (penrisk.effects.user); the shipped
# library is penrisk.effects.library.LIBRARY, complete at import.
USER_EFFECTS: dict[str, Effect] = {}


def register(effect: Effect) -> Effect:
    """Register a user effect under its name; a shipped effect's name is refused."""
    # A user effect may not shadow a shipped one; a user file loaded again (or another
    # file declaring the same name) replaces the earlier user effect.
    if effect.name in LIBRARY:
        raise EffectError(f"effect name {effect.name!r} is already taken by penrisk's effect "
                          "library; give your effect another name")
    USER_EFFECTS[effect.name] = effect
    return effect


def known_effects() -> dict[str, Effect]:
    """Every effect that can be switched on by name: the library's, then the user's."""
    return {**LIBRARY, **USER_EFFECTS}


def get_effect(name: str) -> Effect:
    known = known_effects()
    try:
        return known[name]
    except KeyError:
        raise EffectError(f"unknown effect {name!r}{did_you_mean(name, known)}; "
                          f"known effects: {', '.join(sorted(known)) or '(none)'}") from None


def _core_sources() -> list[Path]:
    import penrisk.core

    # The kernel template and everything it imports (forces, layout, hooks, jit).
    core = Path(penrisk.core.__file__).parent
    return sorted(core.glob("*.py"))


_CORE_DIGESTS: dict[tuple, bytes] = {}


def _core_digest() -> bytes:
    """The SHA-256 of every core source (:func:`_core_sources`), hashed again only when a
    file's modification time or size changes (as numba's own cache decides), so that
    reaching a compiled module (:attr:`Model.kernel`, :attr:`Model.planar`) costs a few
    stat calls, not reading and hashing the sources each time (0.5 ms; a planar simulate
    reaches two modules)."""
    paths = _core_sources()
    stamps = tuple((str(p), st.st_mtime_ns, st.st_size) for p in paths for st in (p.stat(),))
    digest = _CORE_DIGESTS.get(stamps)
    if digest is None:
        h = hashlib.sha256()
        for path in paths:
            h.update(path.read_bytes())
        digest = h.digest()
        _CORE_DIGESTS.clear()
        _CORE_DIGESTS[stamps] = digest
    return digest


def core_source_digest() -> str:
    """A short digest of every core source (:func:`_core_digest`): results computed by
    code of another digest may hold other numbers (a campaign's ``--resume`` refuses
    chunks of another, see ``penrisk.campaign.runner``)."""
    return _core_digest().hex()[:16]


def cache_dir() -> Path:
    root = os.environ.get("PENRISK_CACHE_DIR")
    base = Path(root) if root else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "penrisk"
    path = base / "kernels"
    path.mkdir(parents=True, exist_ok=True)
    return path


class Model:
    """A model variant: the baseline plus the named effects, compiled into one kernel.

    >>> Model()                       # the baseline of docs/model/baseline.md, every effect neglected
    >>> Model(["depth_hardening"])    # one effect switched on
    """

    _kernels: dict[str, object] = {}

    def __init__(self, effects: Sequence[str | Effect] = (),
                 values: Mapping[str, float] | None = None, *,
                 profile_layers: int | None = None):
        if profile_layers is not None and (isinstance(profile_layers, bool)
                                           or not isinstance(profile_layers, int)
                                           or profile_layers < 0):
            raise EffectError(f"profile_layers = {profile_layers!r} must be None "
                              "(homogeneous ground) or a count of layers >= 0")
        self.profile_layers = profile_layers
        self.effects: tuple[Effect, ...] = tuple(
            e if isinstance(e, Effect) else get_effect(e) for e in effects)
        names = [e.name for e in self.effects]
        if len(set(names)) != len(names):
            raise EffectError(f"an effect is switched on twice: {names}")
        self.values: dict[str, float] = {}
        for key, value in (values or {}).items():
            self.values[key] = self.check_value(key, value)

    def check_value(self, key: str, value) -> float:
        """``value`` as the float of effect parameter ``key`` (``effect.param``), or an
        :class:`EffectError` naming the parameter and what would be valid."""
        bounds = dict(zip(self.param_names, self.param_bounds))
        if key not in bounds:
            raise EffectError(self.unknown_parameter_message(key))
        lo, hi = bounds[key]
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise EffectError(f"effect parameter {key} = {value!r} is not a number") from None
        if isinstance(value, bool) or not math.isfinite(number):
            raise EffectError(f"effect parameter {key} = {value!r} must be a finite number")
        if not lo <= number <= hi:
            raise EffectError(f"effect parameter {key} = {number:g} is outside its declared "
                              f"bounds [{lo:g}, {hi:g}]")
        return number

    def unknown_parameter_message(self, key: str) -> str:
        """Why ``key`` is no parameter of this model: a typo, or an effect not switched on."""
        effect = key.split(".", 1)[0]
        on = [e.name for e in self.effects]
        if effect not in on:
            if effect in known_effects():
                return (f"{key} is a parameter of effect {effect}, which is not switched on: "
                        f"switch it on first (--effect {effect}, or effects = [\"{effect}\"] "
                        f"in a [model] table)")
            known = on + sorted(known_effects())
            return (f"{key}: {effect!r} is not an effect{did_you_mean(effect, known)}; "
                    f"switched on: {', '.join(on) or '(none)'}")
        return (f"unknown effect parameter {key!r}{did_you_mean(key, self.param_names)}; "
                f"the parameters of this model are {', '.join(self.param_names) or '(none)'}")

    def with_values(self, values: Mapping[str, float]) -> "Model":
        """The same effects with ``values`` set on top of this model's own."""
        return Model(self.effects, {**self.values, **dict(values)},
                     profile_layers=self.profile_layers)

    def with_profile(self, layers: int | None) -> "Model":
        """The same model on a soil profile of ``layers`` layers above the base soil
        (``None``: homogeneous ground, the baseline laws; 0: a base soil with a strength
        alone).  Each count compiles a kernel variant of its own (docs/model/layers.md)."""
        if layers == self.profile_layers:
            return self
        return Model(self.effects, self.values, profile_layers=layers)

    def for_impact(self, impact) -> "Model":
        """This model with the soil profile an :class:`~penrisk.parameters.Impact` needs."""
        return self.with_profile(len(impact.layers) if impact.profiled else None)

    @property
    def profile_names(self) -> list[str]:
        """The kernel input columns of the soil profile, after the effect parameters: the
        base soil's ``strength_Pa``, then ``layer{k}.{field}`` for each layer from the
        surface down (:data:`penrisk.core.profile.LAYER_FIELDS`)."""
        if self.profile_layers is None:
            return []
        from penrisk.core.profile import LAYER_FIELDS
        return ["strength_Pa"] + [f"layer{k}.{f}" for k in range(1, self.profile_layers + 1)
                                  for f in LAYER_FIELDS]

    @property
    def column_names(self) -> list[str]:
        """Every kernel input column of this variant: the impact's inputs
        (:data:`penrisk.core.layout.INPUTS`), the effect parameters, the soil profile's."""
        from penrisk.core.layout import INPUTS
        return list(INPUTS) + self.param_names + self.profile_names

    @property
    def theta(self) -> list[float]:
        """The effect parameters in kernel order: the values set, else the declared initial."""
        return [self.values.get(n, init) for n, init in zip(self.param_names, self.param_initial)]

    def describe(self) -> dict:
        """Effects, user effect files (path and sha256) and every parameter value: what a
        result needs to say which model made it."""
        files = {}
        for e in self.effects:
            if e.source_file:
                files[e.source_file] = hashlib.sha256(Path(e.source_file).read_bytes()).hexdigest()
        return {"effects": [e.name for e in self.effects],
                "effect_files": [{"path": p, "sha256": h} for p, h in files.items()],
                "values": dict(zip(self.param_names, self.theta))}

    @property
    def name(self) -> str:
        return "+".join(e.name for e in self.effects) or "baseline"

    def stability_terms(self, rows) -> dict:
        """The stiff terms the switched-on effects add, per kernel row, for the step check
        (:func:`penrisk.core.stability.check_step` and ``max_stable_dt``'s ``extra``).

        The effects' force derivatives are measured by the variant's own kernel
        (``effect_rates``: central differences over the depths and speeds each row can
        reach), so a user effect is checked like a shipped one; the baseline adds none.
        """
        if not self.effects or len(rows) == 0:
            return {}
        import numpy as np

        from penrisk.core.stability import depth_bound, effect_terms

        rows = np.ascontiguousarray(rows, dtype=np.float64)
        out = np.zeros((len(rows), 2))
        self.kernel.effect_rates(rows, depth_bound(rows), out)
        return effect_terms(rows, out[:, 0], out[:, 1], label=f"effects {self.name}")

    @property
    def param_names(self) -> list[str]:
        return [n for e in self.effects for n in e.param_names]

    @property
    def param_initial(self) -> list[float]:
        return [float(b[0]) for e in self.effects for b in e.params.values()]

    @property
    def param_bounds(self) -> list[tuple[float, float]]:
        return [(float(b[1]), float(b[2])) for e in self.effects for b in e.params.values()]

    def __reduce__(self):
        # Pickled by what it is, not by its functions: a user effect's functions live in a
        # module imported from a file, which a dask worker cannot import by name.  The
        # file's text travels along, so a worker on another machine can load it too.
        specs = []
        for e in self.effects:
            if e.source_file:
                specs.append(("file", e.name, e.source_file, Path(e.source_file).read_text()))
            else:
                specs.append(("library", e.name))
        return (_rebuild_model, (tuple(specs), dict(self.values), self.profile_layers))

    def __repr__(self):
        extra = "" if self.profile_layers is None else f", profile_layers={self.profile_layers}"
        if self.values:
            return f"Model({[e.name for e in self.effects]!r}, values={self.values!r}{extra})"
        return f"Model({[e.name for e in self.effects]!r}{extra})"

    @property
    def kernel(self):
        """The compiled kernel module of this variant (compiled, or loaded from cache).

        The baseline goes through the same path as every variant.  numba's on-disk cache
        only notices edits to the file that holds a jitted function, not to the functions
        it calls; naming the generated module after a hash of every source it compiles in
        means an edited force law can never be served from a stale cache.
        """
        key = self._key()
        if key not in Model._kernels:
            Model._kernels[key] = self._build(key)
        return Model._kernels[key]

    @property
    def planar(self):
        """The compiled planar module of this variant (:mod:`penrisk.core.planar`
        compiled against this model's effect hooks, as :attr:`kernel` is; without effects,
        the baseline's, which runs every soil profile).

        Built as a variant even for the baseline: under a name that hashes every core
        source, since its code links the force laws of other files
        (:mod:`penrisk.core.forces`, :mod:`penrisk.core.profile`), whose edits numba's
        cache of ``penrisk.core.planar`` itself would not notice (it checks only the
        function's own file)."""
        model = self if self.effects else Model()
        key = "planar_" + model._key()
        if key not in Model._kernels:
            from penrisk.core import planar
            Model._kernels[key] = model._build(key, planar)
        return Model._kernels[key]

    @property
    def planar_lanes(self):
        """The planar lane driver (:mod:`penrisk.core.planar_lanes`, the baseline's laws
        on the kernel's lanes), compiled as a variant is, on the laws of the baseline's
        :attr:`planar` (its imports from ``penrisk.core.planar`` are taken from there):
        it inlines those laws and calls that module's scalar loop, so it too must be
        rebuilt when any core source changes.  ``None`` for a model with effects (their
        planar impacts run on the scalar loop, :attr:`planar`)."""
        if self.effects:
            return None
        key = "planar_lanes_" + Model()._key()
        if key not in Model._kernels:
            from penrisk.core import planar_lanes
            laws = Model().planar.__name__
            # built as the baseline (no hook block to fill: the driver has none)
            Model._kernels[key] = Model()._build(key, planar_lanes,
                                                 imports={"penrisk.core.planar": laws})
        return Model._kernels[key]

    def is_cached(self) -> bool:
        """Whether numba's disk cache already holds this variant's compiled kernel (so
        the first call loads machine code instead of compiling for tens of seconds)."""
        modname = f"penrisk_variant_{self._key()}"
        pycache = cache_dir() / "__pycache__"
        # Either entry point (fixed step, step control): each compiles on its first use.
        return any(pycache.glob(f"{modname}.run_batch_*-*.nbi"))

    def planar_is_cached(self) -> bool:
        """Whether numba's disk cache already holds this variant's compiled planar model
        (:attr:`planar`: the off-vertical integrator, which compiles on its first use like
        the kernel, about 20 s)."""
        module = self.planar
        # numba's cache folder for the module (a private attribute of its dispatcher: where
        # a numba no longer has it, this says "not cached", and the notice is only shown).
        index = getattr(getattr(module.integrate, "_cache", None), "cache_path", None)
        if index is None:
            return False
        # integrate and integrate_batch: either entry point leaves its index there.
        return any(Path(index).glob(f"{Path(module.__file__).stem}.integrate*-*.nbi"))

    def _key(self) -> str:
        h = hashlib.sha256()
        h.update(_core_digest())
        for e in self.effects:
            h.update(e.fingerprint().encode())
        if self.profile_layers is not None:
            h.update(f"profile:{self.profile_layers}".encode())
        return h.hexdigest()[:16]

    def _build(self, key: str, template_module=None, imports=None):
        """The template module's source (the kernel's by default) with this model's hook
        block, as a module named after ``key``; ``imports`` maps a module the template
        imports from to the (built) module to import from instead."""
        if template_module is None:
            from penrisk.core import kernel as template_module
        template = Path(template_module.__file__).read_text()
        for old, new in (imports or {}).items():
            line = f"from {old} import "
            if line not in template:
                raise RuntimeError(f"{template_module.__name__} has no {line!r} to redirect")
            template = template.replace(line, f"from {new} import ")
        if self.effects or self.profile_layers is not None:
            start, end = template.index(_BLOCK_START), template.index(_BLOCK_END)
            source = template[:start] + self._hook_block() + template[end + len(_BLOCK_END):]
        else:
            source = template  # the baseline: the template's own hooks neglect every effect
        modname = f"penrisk_variant_{key}"
        path = cache_dir() / f"{modname}.py"
        if not path.exists() or path.read_text() != source:
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(source)
            os.replace(tmp, path)  # atomic: concurrent builders never see half a file
        spec = importlib.util.spec_from_file_location(modname, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[modname] = module
        spec.loader.exec_module(module)
        return module

    def _hook_block(self) -> str:
        """Source of the hook block composing this variant's effects."""
        lines = [f"{_BLOCK_START} (generated for: {self.name})", "from penrisk.core.jit import jit as _jit, lane_inline as _lane_inline"]
        offset = 0
        calls = {h: [] for h in HOOKS}
        for i, e in enumerate(self.effects):
            n = len(e.params)
            th = "(" + "".join(f"theta[{k}], " for k in range(offset, offset + n)) + ")"
            offset += n
            for hook, fn in e.hooks.items():
                alias = f"_effect_{i}_{hook}"
                if e.source_file:
                    from penrisk.effects.user import content_addressed_copy
                    copy = content_addressed_copy(Path(e.source_file).read_text(),
                                                  Path(e.source_file).name)
                    lines += [
                        "from penrisk.effects.user import load_effect_function as _load",
                        f"{alias} = _load({str(copy)!r}, {e.name!r})",
                    ]
                else:
                    lines.append(f"from {fn.__module__} import {fn.__name__} as {alias}")
                if e.signature == "zvt":
                    args = f"z, v, {th}"
                elif hook == "added_mass":
                    args = f"row, {th}"
                elif hook == "extra_force":
                    args = f"z, v, z_max, row, {th}"
                else:
                    args = f"z, v, row, {th}"
                calls[hook].append(f"{alias}({args})")
        from penrisk.core.layout import N_INPUTS
        # Column k of the impact is table[i * a + k * b] (see penrisk.core.kernel._soil).
        row_items = "".join(f"table[i * a + {k} * b], " for k in range(N_INPUTS))
        theta_items = "".join(f"table[i * a + {N_INPUTS + k} * b], " for k in range(offset))
        lines += ["", "", "@_jit(inline=_lane_inline)", "def row_values(table, at):",
                  "    i, a, b = at", f"    return ({row_items})",
                  "", "", "@_jit(inline=_lane_inline)", "def theta_values(table, at):",
                  "    i, a, b = at", f"    return ({theta_items})", ""]
        lines.append(f"BEARING_VARIES = {bool(calls['bearing_factor'])}")
        lines.append(f"DRAG_VARIES = {bool(calls['drag_factor'])}")
        lines.append(f"HAS_EXTRA_FORCE = {bool(calls['extra_force'])}")
        lines.append(f"HAS_ADDED_MASS = {bool(calls['added_mass'])}")
        n_layers = -1 if self.profile_layers is None else self.profile_layers
        lines.append(f"PROFILE_LAYERS = {n_layers}")
        lines.append(f"PROFILE_COL = {N_INPUTS + offset}")
        lines.append(f"PROFILE_SLOT = {N_INPUTS + offset + len(self.profile_names)}")
        lines += ["", "", "@_jit(inline=_lane_inline)", "def extra_force(z, v, z_max, row, theta):",
                  f"    return {' + '.join(calls['extra_force']) or '0.0'}",
                  "", "", "@_jit(inline=_lane_inline)", "def bearing_factor(z, v, row, theta):",
                  f"    return {' * '.join(calls['bearing_factor']) or '1.0'}",
                  "", "", "@_jit(inline=_lane_inline)", "def drag_factor(z, v, row, theta):",
                  f"    return {' * '.join(calls['drag_factor']) or '1.0'}",
                  "", "", "@_jit(inline=_lane_inline)", "def added_mass(row, theta):",
                  f"    return {' + '.join(calls['added_mass']) or '0.0'}", ""]
        return "\n".join(lines) + "\n"


def _rebuild_model(specs, values, profile_layers=None) -> Model:
    from penrisk.effects.user import effect_from_source
    effects = []
    for kind, name, *source in specs:
        effects.append(effect_from_source(*source, name) if kind == "file" else get_effect(name))
    return Model(effects, values, profile_layers=profile_layers)


BASELINE = Model()

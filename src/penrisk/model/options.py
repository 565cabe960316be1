"""One way to name a model, for every command and for a campaign's ``[model]`` table.

A model is built from, in this order (each later one adds to or overrides the earlier):

1. a model file (``--model FILE.toml``): its effects and values;
2. library effects by name (``--effect NAME``), switched on after the file's;
3. user effect files (``--effect-file FILE.py``): every effect a file declares;
4. values by dotted name (``--set EFFECT.PARAM=VALUE``).

An unknown effect or parameter gets a did-you-mean error; a parameter of an effect that is
not switched on, and a value outside the declared bounds, get errors that say so.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from penrisk.effects.registry import Effect, Model

IMPACT_SECTIONS = ("probe", "limiter", "soil", "impact", "solver")
"""Dotted names that start with one of these describe the impact, not an effect."""


def resolve_model(effects: Sequence[str | Effect] = (), effect_files: Sequence[str | Path] = (),
                  model_file: str | Path | None = None,
                  values: Mapping[str, float] | None = None):
    """The :class:`~penrisk.Model` named by these options, and the model file read (or None).

    Parameters
    ----------
    effects : library effect names (or :class:`~penrisk.Effect` objects)
    effect_files : user effect files; every effect each declares is switched on
    model_file : a model file from ``penrisk calibrate --export-model``
    values : ``{"effect.param": value}``, on top of the file's values

    Returns
    -------
    (Model, ModelFile or None)
    """
    from penrisk.effects.user import load_effects_file
    from penrisk.model.file import read_model_file

    mf = read_model_file(model_file) if model_file is not None else None
    chosen: list[Effect | str] = list(mf.model.effects) if mf else []
    file_values = dict(mf.model.values) if mf else {}
    names = {e.name if isinstance(e, Effect) else e for e in chosen}
    extra: list[Effect | str] = list(effects)
    for f in effect_files:
        extra += load_effects_file(f)
    for e in extra:
        name = e.name if isinstance(e, Effect) else e
        if name in names:
            continue  # named twice (a file's effect and --effect): switched on once
        names.add(name)
        chosen.append(e)
    model = Model(chosen)
    return Model(model.effects, {**file_values, **dict(values or {})}), mf


def split_effect_values(sets: Mapping[str, object]) -> tuple[dict, dict]:
    """``--set`` items split into ``(impact settings, effect values)``.

    A key whose first part is one of :data:`IMPACT_SECTIONS` (``soil.Cms``) or that has no
    dot (``limiter=none``) describes the impact; any other dotted key
    (``depth_hardening.h``) is an effect parameter, checked when the model is built.
    """
    impact, effect = {}, {}
    for key, value in sets.items():
        head = key.split(".", 1)[0]
        if "." not in key or head in IMPACT_SECTIONS:
            impact[key] = value
        else:
            effect[key] = value
    return impact, effect


__all__ = ["IMPACT_SECTIONS", "resolve_model", "split_effect_values"]

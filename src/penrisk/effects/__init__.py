"""Physical effects beyond the baseline, each a named, switchable term.

``Model()`` is the baseline with every effect neglected; ``Model(["name", ...])`` switches
effects on.  The library lives in :mod:`penrisk.effects.library`; users add their own with
:func:`penrisk.effect` in a file of their own.
"""

from penrisk.effects.registry import BASELINE, LIBRARY, Effect, EffectError, Model, get_effect

__all__ = ["BASELINE", "LIBRARY", "Effect", "EffectError", "Model", "get_effect"]

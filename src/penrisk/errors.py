"""The root of every error penrisk raises for bad input.

Each subclass (``ParameterError``, ``DropTestError``, ``StepSizeError``, ``EffectError``,
...) says in its message what is wrong, where (file, row, key or argument) and what would
be valid.  They derive from ``ValueError`` so plain ``except ValueError`` code still works.
"""


class InputError(ValueError):
    """Bad input from the user: the message says what, where and what would be valid."""

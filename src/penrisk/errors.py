"""The root of every error penrisk raises for bad input.

Each subclass (``ParameterError``, ``DropTestError``, ``StepSizeError``, ``EffectError``,
``OutputError``, ...) says in its message what is wrong, where (file, row, key or argument)
and what would be valid.  They derive from ``ValueError`` so plain ``except ValueError`` code still works.
"""


class InputError(ValueError):
    """Bad input from the user: the message says what, where and what would be valid."""


class OutputError(InputError):
    """An output cannot be written where it was asked to go: its directory is missing or
    read-only, a directory is in the way, the disk is full, ...  The message names the path
    and why; the commands check their outputs before any work wherever they can."""

"""A model as a user names it: effects (library names and user effect files) plus values for
their parameters, and, once calibrated, the fitted soil coefficients and the joint
covariance of everything fitted.

- :func:`resolve_model` builds a :class:`~penrisk.Model` from effect names, effect files, a
  model file and dotted values, the same way for every command (``--effect``,
  ``--effect-file``, ``--model``, ``--set EFFECT.PARAM=VALUE``) and for a campaign's
  ``[model]`` table.
- :class:`ModelFile` is a model written by ``penrisk calibrate --export-model``
  (:func:`read_model_file`, :func:`model_file_text`).
"""

from penrisk.model.file import (
    FORMAT_VERSION, ModelFile, ModelFileError, effect_file_refs, model_file_text,
    read_model_file, write_model_file,
)
from penrisk.model.options import resolve_model, split_effect_values

__all__ = ["FORMAT_VERSION", "ModelFile", "ModelFileError", "effect_file_refs",
           "model_file_text", "read_model_file", "resolve_model", "split_effect_values",
           "write_model_file"]

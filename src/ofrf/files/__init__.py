"""File specs: model files, excitation tables, the strict pydantic base and the one-line error formatter.

* :mod:`~ofrf.files.model_file` — model files (TOML, schema version 1): :func:`load_model`,
  :func:`save_model`, :func:`model_from_dict`, :func:`model_to_dict`.
* :mod:`~ofrf.files.excitation_file` — the ``[excitation]`` table: :class:`ExcitationSpec`,
  :func:`excitation_from_spec`, :func:`excitation_to_dict`.
* :mod:`~ofrf.files.base` — :class:`StrictModel` (unknown keys are errors), :func:`format_validation_error`
  (``file: key.path: what``) and :class:`FieldError` for validators that point below their field.
* :mod:`~ofrf.files.values` — :data:`Float`, a finite number (not a boolean, ASCII decimal text).
"""

from .base import FieldError as FieldError
from .base import StrictModel as StrictModel
from .base import format_validation_error as format_validation_error
from .excitation_file import ExcitationSpec as ExcitationSpec
from .excitation_file import excitation_from_spec as excitation_from_spec
from .excitation_file import excitation_to_dict as excitation_to_dict
from .model_file import MAX_FILE_BYTES as MAX_FILE_BYTES
from .model_file import SCHEMA_VERSION as SCHEMA_VERSION
from .model_file import ModelFile as ModelFile
from .model_file import load_model as load_model
from .model_file import model_from_dict as model_from_dict
from .model_file import model_to_dict as model_to_dict
from .model_file import save_model as save_model
from .values import Float as Float
from .values import finite_float as finite_float

__all__ = [
    "FieldError",
    "StrictModel",
    "format_validation_error",
    "ExcitationSpec",
    "excitation_from_spec",
    "excitation_to_dict",
    "MAX_FILE_BYTES",
    "SCHEMA_VERSION",
    "ModelFile",
    "load_model",
    "model_from_dict",
    "model_to_dict",
    "save_model",
    "Float",
    "finite_float",
]

"""Excitation tables in files: the ``[excitation]`` table of a model file (study files use it too).

::

    [excitation]
    type = "base_sine"      # "sine", "base_sine" or "multitone"
    amplitude = 0.05        # sine, base_sine: m (base displacement) or the input's unit
    frequency = 7.6         # sine, base_sine: Hz
    phase = 0.0             # rad
    convention = "physical" # base_sine: "physical" or "thesis"
    input = "xb"            # optional: the input driven (default: the model's first)
    # multitone: amplitudes = [...], frequencies = [...] (Hz), phases = [...] (rad)
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import ConfigDict

from ..errors import ModelError, OfrfError
from ..excitation import BaseSine, Excitation, Multitone, Sine
from .base import StrictModel, one_line
from .values import Float

__all__ = ["ExcitationSpec", "excitation_from_spec", "excitation_to_dict"]


class ExcitationSpec(StrictModel):
    """The ``[excitation]`` table (validated, not yet checked against a model)."""

    model_config = ConfigDict(frozen=True)

    type: Literal["sine", "base_sine", "multitone"]
    amplitude: Float | None = None
    frequency: Float | None = None
    phase: Float = 0.0
    convention: Literal["physical", "thesis"] = "physical"
    input: str | None = None
    amplitudes: list[Float] | None = None
    frequencies: list[Float] | None = None
    phases: list[Float] | None = None


def excitation_from_spec(spec: ExcitationSpec, source: str) -> Sine | Multitone:
    """The excitation an ``[excitation]`` table describes.

    Parameters
    ----------
    spec
        The validated table.
    source
        Name of the file, put first in error messages.

    Returns
    -------
    Sine, BaseSine or Multitone
        Amplitudes in the input's unit (m for a base displacement), frequencies in Hz, phases in rad.

    Raises
    ------
    ModelError
        A key the type needs is missing, or a value the excitation refuses (one line:
        ``source: excitation.key: what``).
    """
    if spec.type in ("sine", "base_sine"):
        for f in ("amplitude", "frequency"):
            if getattr(spec, f) is None:
                raise ModelError(f"{source}: excitation.{f}: required for type = '{spec.type}'")
    elif spec.amplitudes is None or spec.frequencies is None:
        raise ModelError(f"{source}: excitation: amplitudes and frequencies are required for type = 'multitone'")
    try:
        if spec.type == "sine":
            return Sine(spec.amplitude, spec.frequency, phase=spec.phase, input=spec.input)
        if spec.type == "base_sine":
            return BaseSine(spec.amplitude, spec.frequency, phase=spec.phase, input=spec.input,
                            convention=spec.convention)
        return Multitone(spec.amplitudes, spec.frequencies, phases=spec.phases, input=spec.input)
    except OfrfError as exc:
        raise ModelError(one_line(f"{source}: excitation: {exc}")) from None


def excitation_to_dict(excitation: Excitation) -> dict[str, Any]:
    """An excitation as an ``[excitation]`` table (the inverse of :func:`excitation_from_spec`).

    Parameters
    ----------
    excitation
        A scalar :class:`~ofrf.excitation.Sine` or :class:`~ofrf.excitation.BaseSine`, or a
        :class:`~ofrf.excitation.Multitone`.

    Returns
    -------
    dict
        TOML-ready data.

    Raises
    ------
    ModelError
        For a batch of sines or another type.
    """
    if isinstance(excitation, Multitone):
        d: dict[str, Any] = {"type": "multitone", "amplitudes": list(excitation.amplitudes),
                             "frequencies": list(excitation.frequencies), "phases": list(excitation.phases)}
    elif isinstance(excitation, Sine):
        if excitation.size != 1:
            raise ModelError("only a scalar excitation can be saved in a model file")
        d = {"type": "base_sine" if isinstance(excitation, BaseSine) else "sine",
             "amplitude": float(excitation.amplitude), "frequency": float(excitation.frequency),
             "phase": float(excitation.phase)}
        if isinstance(excitation, BaseSine):
            d["convention"] = excitation.convention
    else:
        raise ModelError(f"cannot save an excitation of type {type(excitation).__name__}")
    if excitation.input is not None:
        d["input"] = excitation.input
    return d

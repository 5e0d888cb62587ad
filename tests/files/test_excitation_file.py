"""The ``[excitation]`` table: validation, the excitation it builds, and back."""

from __future__ import annotations

import pytest

from ofrf.errors import ModelError
from ofrf.excitation import BaseSine, Multitone, Sine
from ofrf.files import ExcitationSpec, excitation_from_spec, excitation_to_dict


@pytest.mark.parametrize("excitation", [
    Sine(0.2, 1.0),
    Sine(3.0, 2.5, phase=0.5, input="u"),
    BaseSine(0.05, 7.6),
    BaseSine(0.05, 7.6, convention="thesis", input="xb"),
    Multitone([1.0, 0.5], [1.0, 3.0], phases=[0.0, 0.25]),
])
def test_round_trip(excitation):
    table = excitation_to_dict(excitation)
    again = excitation_from_spec(ExcitationSpec.model_validate(table), "m.toml")
    assert again == excitation and type(again) is type(excitation)


@pytest.mark.parametrize("table, fragment", [
    ({"type": "sine", "frequency": 1.0}, "m.toml: excitation.amplitude: required for type = 'sine'"),
    ({"type": "base_sine", "amplitude": 0.05}, "m.toml: excitation.frequency: required for type = 'base_sine'"),
    ({"type": "multitone", "amplitudes": [1.0]}, "m.toml: excitation: amplitudes and frequencies are required"),
    ({"type": "sine", "amplitude": -1.0, "frequency": 1.0}, "m.toml: excitation: "),
])
def test_incomplete_or_refused_tables(table, fragment):
    with pytest.raises(ModelError) as info:
        excitation_from_spec(ExcitationSpec.model_validate(table), "m.toml")
    assert str(info.value).startswith(fragment) and "\n" not in str(info.value)


def test_spec_is_strict_and_frozen():
    with pytest.raises(ValueError, match="Extra inputs"):
        ExcitationSpec.model_validate({"type": "sine", "amplitude": 1.0, "frequency": 1.0, "wobble": 1})
    spec = ExcitationSpec(type="sine", amplitude=1.0, frequency=1.0)
    with pytest.raises(ValueError):
        spec.amplitude = 2.0


def test_only_scalar_excitations_are_saved():
    with pytest.raises(ModelError, match="only a scalar excitation"):
        excitation_to_dict(Sine([1.0, 2.0], 1.0))
    with pytest.raises(ModelError, match="cannot save an excitation of type str"):
        excitation_to_dict("sine")

"""Model files: round trip, shipped examples, one-line errors."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf.errors import ModelError
from ofrf.excitation import BaseSine, Sine
from ofrf.model import quarter_car_1dof, sdof_nondimensional
from ofrf.files import load_model, model_to_dict, save_model

from ..conftest import EXAMPLES

_ARRAYS = ("M", "C", "K", "forcing", "W", "coef", "acts", "pd", "pv", "out_q", "out_dq", "out_ddq", "out_u",
           "out_terms")


def assert_same_numeric(s1, s2):
    n1, n2 = s1.numeric(), s2.numeric()
    for f in _ARRAYS:
        np.testing.assert_array_equal(getattr(n1, f), getattr(n2, f), err_msg=f)
    assert s1.output_names == s2.output_names
    assert s1.parameter_values == s2.parameter_values


@pytest.mark.parametrize("system", [quarter_car_1dof(a=1882.0, b=1641.0),
                                    sdof_nondimensional(form="ab", a=3.89, b=-0.77)])
def test_round_trip(tmp_path, system):
    path = save_model(system, tmp_path / "m.toml", excitation=BaseSine(0.05, 7.6) if system.n_dofs == 1 and
                      system.inputs[0].kind == "displacement" else Sine(0.2, 1.0))
    loaded, exc = load_model(path)
    assert_same_numeric(system, loaded)
    assert loaded == load_model(save_model(loaded, tmp_path / "again.toml"))[0]
    assert exc is not None


def test_round_trip_two_dof(tmp_path, two_dof):
    loaded, exc = load_model(save_model(two_dof, tmp_path / "q2.toml"))
    assert_same_numeric(two_dof, loaded)
    assert exc is None
    assert model_to_dict(two_dof)["coordinates"] == {"stroke": {"zs": 1, "zu": -1}}


def test_examples_match_builders():
    m2, exc2 = load_model(EXAMPLES / "m2_quarter_car.toml")
    assert_same_numeric(m2, quarter_car_1dof(a=1882.0, b=1641.0))
    assert exc2 == BaseSine(0.05, 7.6, convention="physical")
    m1, exc1 = load_model(EXAMPLES / "m1_nondimensional.toml")
    assert_same_numeric(m1, sdof_nondimensional(form="ab", a=3.89, b=-0.77))
    assert exc1 == Sine(0.2, 1.0)


BASE = (EXAMPLES / "m2_quarter_car.toml").read_text()


@pytest.mark.parametrize(
    "edit, fragment",
    [
        (lambda t: t.replace("damping = [[\"c\"]]", "dampng = [[\"c\"]]"), "matrices.dampng: unknown key"),
        (lambda t: t.replace("[matrices]", "[matrix]"), "matrix: unknown key"),
        (lambda t: t.replace('dofs = ["x"]', ""), "dofs: required key is missing"),
        (lambda t: t.replace("version = 1", "version = 2"), "unsupported model file version 2"),
        (lambda t: t.replace("version = 1", ""), "version: required key is missing"),
        (lambda t: t.replace('coefficient = "a"', 'coefficient = "sin(a)"'), "function calls are not allowed"),
        (lambda t: t.replace('coefficient = "a"', 'coefficient = "__import__(os)"'), "function calls are not allowed"),
        (lambda t: t.replace('coefficient = "a"', "coefficient = true"), "terms[0].coefficient: expected a number"),
        (lambda t: t.replace("velocity = { x = 2 }", "velocity = { x = 2.5 }"), "non-negative integer power"),
        (lambda t: t.replace('velocity = { x = 2 }', 'velocity = { z = 2 }'), "unknown coordinate 'z'"),
        (lambda t: t.replace('m = { value = 290.0', 'm = { value = -290.0'), "mass of dof x must be positive"),
        (lambda t: t.replace('m = { value = 290.0', 'm = { value = "heavy"'), "parameters.m.value"),
        (lambda t: t.replace('stiffness = [["k"]]', 'stiffness = [["kk"]]'), "unknown parameter 'kk'"),
        (lambda t: t.replace('type = "base_sine"', 'type = "square"'), "excitation.type"),
        (lambda t: t.replace('amplitude = 0.05', 'amplitude = -0.05'), "amplitude must be non-negative"),
        (lambda t: t.replace('[excitation]', '[excitation]\nwobble = 1'), "excitation.wobble: unknown key"),
        (lambda t: t + "\n[[[", "invalid TOML"),
    ],
)
def test_bad_files_give_one_line(tmp_path, edit, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(edit(BASE))
    with pytest.raises(ModelError) as info:
        load_model(path)
    msg = str(info.value)
    assert msg.startswith("bad.toml: "), msg
    assert fragment in msg, msg
    assert "\n" not in msg


def test_missing_file(tmp_path):
    with pytest.raises(ModelError, match="no such file"):
        load_model(tmp_path / "nope.toml")


def test_force_input_rejects_base_sine(tmp_path):
    text = (EXAMPLES / "m1_nondimensional.toml").read_text().replace('type = "sine"', 'type = "base_sine"')
    path = tmp_path / "m1.toml"
    path.write_text(text)
    with pytest.raises(ModelError, match="BaseSine needs a displacement input"):
        load_model(path)

"""The strict base and the one-line validation-error formatter of every file reader."""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

import pytest
from pydantic import BeforeValidator, ConfigDict, Field, ValidationError, field_validator

from ofrf.files import FieldError, Float, StrictModel, format_validation_error


class Window(StrictModel):
    lo: float
    hi: float


class Term(StrictModel):
    name: str
    power: int = 1
    window: Window | None = None


def _rows(v: Any) -> Any:
    for i, row in enumerate(v):
        for j, x in enumerate(row):
            if x < 0:
                raise FieldError(f"[{i}][{j}]", f"expected a non-negative entry, got {x}")
    return v


def _weights(v: Any) -> Any:
    for key, x in v.items():
        if x == 0:
            raise FieldError(f".{key}", "a weight must not be zero")
    return v


class Sweep(StrictModel):
    kind: Literal["sweep"]
    name: str
    order: int = 3


class Gfrf(StrictModel):
    kind: Literal["gfrf"]
    name: str
    at: list[float]

    @field_validator("at")
    @classmethod
    def _at(cls, v: list[float]) -> list[float]:
        if not v:
            raise ValueError("expected at least one frequency")
        return v


class Builder(StrictModel):
    builder: Literal["sdof"]
    a: float


class Doc(StrictModel):
    name: str = ""
    amplitude: Float = 1.0
    terms: list[Term] = []
    matrix: Annotated[list[list[float]], BeforeValidator(_rows)] = []
    weights: Annotated[dict[str, float], BeforeValidator(_weights)] = {}
    table: dict[str, float] = {}
    model: Union[str, Annotated[Union[Builder], Field(discriminator="builder")]] = "m.toml"
    step: list[Annotated[Union[Sweep, Gfrf], Field(discriminator="kind")]] = []


def message(data: dict[str, Any], *, with_data: bool = True) -> str:
    with pytest.raises(ValidationError) as info:
        Doc.model_validate(data)
    return format_validation_error(info.value, "doc.toml", data if with_data else None)


def test_strict_model_refuses_unknown_keys_and_merges_settings():
    with pytest.raises(ValidationError):
        Window.model_validate({"lo": 0.0, "hi": 1.0, "mid": 0.5})

    class Frozen(StrictModel):
        model_config = ConfigDict(frozen=True)
        x: float

    f = Frozen(x=1.0)
    with pytest.raises(ValidationError):
        f.x = 2.0
    with pytest.raises(ValidationError, match="Extra inputs"):
        Frozen.model_validate({"x": 1.0, "y": 2.0})


@pytest.mark.parametrize("data, expected", [
    ({"nmae": "x"}, "doc.toml: nmae: unknown key"),
    ({"terms": [{"power": 2}]}, "doc.toml: terms[0].name: required key is missing"),
    # a misspelt key also makes a required one missing: the unknown key is reported
    ({"terms": [{"nmae": "t"}]}, "doc.toml: terms[0].nmae: unknown key"),
    ({"terms": [{"name": "t", "window": {"lo": 0.0}}]}, "doc.toml: terms[0].window.hi: required key is missing"),
    ({"amplitude": "１641"}, "doc.toml: amplitude: expected a number, got the text '１641' (write numbers with "
                             "ASCII digits, no '_' or spaces)"),
    ({"amplitude": True}, "doc.toml: amplitude: expected a number, got a boolean"),
    ({"terms": [{"name": "t", "power": [1]}]}, "doc.toml: terms[0].power: Input should be a valid integer, got [1]"),
    ({"name": 5}, "doc.toml: name: Input should be a valid string, got 5"),
    ({"terms": "x"}, "doc.toml: terms: Input should be a valid list, got 'x'"),
])
def test_messages(data, expected):
    assert message(data) == expected
    assert message(data, with_data=False) == expected  # nothing here needs the data


def test_no_error_is_reported_twice_first_wrong_value_in_schema_order():
    assert message({"amplitude": "x", "name": 5, "terms": 3}).startswith("doc.toml: name: ")
    assert message({"terms": 3, "amplitude": "x"}).startswith("doc.toml: amplitude: ")


def test_field_error_extends_the_key_path():
    assert message({"matrix": [[1.0, 2.0], [3.0, -4.0]]}) == (
        "doc.toml: matrix[1][1]: expected a non-negative entry, got -4.0")
    assert message({"weights": {"x": 1.0, "zs": 0.0}}) == "doc.toml: weights.zs: a weight must not be zero"


def test_keys_quoted_and_control_characters_escaped():
    msg = message({"table": {"a b\n": "x"}})
    assert msg.startswith("doc.toml: table.'a b\\n': Input should be a valid number")
    assert "\n" not in msg
    msg = message({"bad\nkey": 1})
    assert msg == "doc.toml: 'bad\\nkey': unknown key"


def test_long_values_are_abbreviated():
    msg = message({"name": list(range(1000))})
    assert msg.startswith("doc.toml: name: Input should be a valid string, got [0, 1, 2, 3, ...]")
    assert len(msg) < 120
    msg = message({"name": {"k": "v" * 10_000}})
    assert len(msg) < 160 and "v" * 100 not in msg and "..." in msg


def test_union_member_names_are_never_shown():
    # a file name or a builder table: a wrong value inside the table before "should be a string"
    assert message({"model": {"builder": "sdof", "a": "x"}}) == (
        "doc.toml: model.a: Input should be a valid number, unable to parse string as a number, got 'x'")
    assert message({"model": {"builder": "sdof", "a": 1.0, "b": 2}}) == "doc.toml: model.b: unknown key"
    assert message({"model": {"builder": "sdof"}}) == "doc.toml: model.a: required key is missing"
    # neither member: the first member's error
    assert message({"model": 5}) == "doc.toml: model: Input should be a valid string, got 5"
    assert message({"model": 5}, with_data=False) == "doc.toml: model: Input should be a valid string, got 5"


@pytest.mark.parametrize("model, expected", [
    ({"builder": "os.system", "a": 1.0}, "doc.toml: model.builder: expected one of 'sdof', got 'os.system'"),
    ({"a": 1.0}, "doc.toml: model.builder: required key is missing"),
])
def test_discriminator_named_by_its_key(model, expected):
    assert message({"model": model}) == expected


def test_list_items_named_by_the_tag_they_chose():
    step = {"kind": "sweep", "name": "s", "order": "three"}
    assert message({"step": [step]}) == (
        "doc.toml: step[0] (sweep).order: Input should be a valid integer, unable to parse string as an "
        "integer, got 'three'")
    assert message({"step": [{"kind": "gfrf", "name": "g", "at": [1.0]}, {"kind": "gfrf", "name": "h", "at": []}]}) \
        == "doc.toml: step[1] (gfrf).at: expected at least one frequency"
    assert message({"step": [{"kind": "sweep", "name": "s", "frobnicate": 1}]}) == (
        "doc.toml: step[0] (sweep).frobnicate: unknown key")
    # a tag that matches no member names no item
    assert message({"step": [{"kind": "optimise", "name": "s"}]}) == (
        "doc.toml: step[0].kind: expected one of 'sweep', 'gfrf', got 'optimise'")
    assert message({"step": [{"name": "s"}]}) == "doc.toml: step[0].kind: required key is missing"
    # without the data the tag stays in the path, as pydantic gives it
    assert message({"step": [step]}, with_data=False).startswith("doc.toml: step[0].sweep.order: ")


def test_keys_of_the_file_are_not_taken_for_member_names():
    assert message({"str": 1}) == "doc.toml: str: unknown key"
    assert message({"table": {"str": "x"}}).startswith("doc.toml: table.str: Input should be a valid number")
    assert message({"step": [{"kind": "sweep", "name": "s", "int": 1}]}) == "doc.toml: step[0] (sweep).int: unknown key"


def test_top_level_error():
    with pytest.raises(ValidationError) as info:
        Doc.model_validate(["not", "a", "table"])
    msg = format_validation_error(info.value, "doc.toml", ["not", "a", "table"])
    assert msg.startswith("doc.toml: (top level): Input should be a valid dictionary")

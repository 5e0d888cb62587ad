"""Numbers in files: finite, not booleans, ASCII decimal text."""

from __future__ import annotations

import numpy as np
import pytest

from ofrf.files import finite_float


@pytest.mark.parametrize("value, expected", [(3, 3.0), (-2.5, -2.5), ("1e3", 1000.0), ("-.5", -0.5), (np.int64(7), 7.0),
                                             (np.float32(0.5), 0.5)])
def test_numbers(value, expected):
    assert finite_float(value) == expected and type(finite_float(value)) is float


@pytest.mark.parametrize("value, fragment", [
    (True, "got a boolean"),
    (np.bool_(False), "got a boolean"),
    ("１641", "got the text '１641'"),
    ("1_0", "write numbers with ASCII digits"),
    (" 1", "got the text ' 1'"),
    ("nan", "got the text 'nan'"),
    (float("inf"), "expected a finite number, got inf"),
    (10**400, "an integer of 401 digits"),
    ([1.0], "got list [1.0]"),
    (None, "got NoneType None"),
])
def test_refused(value, fragment):
    with pytest.raises(ValueError) as info:
        finite_float(value)
    assert fragment in str(info.value), str(info.value)

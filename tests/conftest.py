"""Shared fixtures and helpers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
SHARED = ROOT.parent / "shared"


def rel_err(a, b) -> float:
    """max |a - b| / max |b| (arrays, complex allowed)."""
    a = np.asarray(a)
    b = np.asarray(b)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.fixture(scope="session")
def m2():
    from ofrf.model import quarter_car_1dof

    return quarter_car_1dof()


@pytest.fixture(scope="session")
def m1_ab():
    from ofrf.model import sdof_nondimensional

    return sdof_nondimensional(form="ab")


@pytest.fixture(scope="session")
def two_dof():
    """Body on a nonlinear suspension over a wheel on a tyre (2 dofs, relative coordinate)."""
    from .helpers import two_dof_system

    return two_dof_system()

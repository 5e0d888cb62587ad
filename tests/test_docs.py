"""Docstring examples run as tests; every public name has a docstring."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import ofrf

MODULES = sorted(
    m.name for m in pkgutil.walk_packages(ofrf.__path__, "ofrf.") if not m.name.endswith("__main__")
)


@pytest.mark.parametrize("name", MODULES)
def test_doctests(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0


def test_public_names_documented():
    missing = []
    for name in ofrf.__all__:
        obj = getattr(ofrf, name)
        if name.startswith("__"):
            continue
        if not (getattr(obj, "__doc__", None) or "").strip():
            missing.append(name)
    assert not missing, missing

"""The published thesis values, read from the package data file ``ofrf/data/thesis_reference.toml``.

That file is the one source of truth for the printed values, their tolerances, our pinned values and the
verdicts (the documentation's verification page is generated from it too); the tests here recompute ours.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from typing import Any

VERDICTS = ("reproduced", "source error", "not reproducible")


def load_entries() -> list[dict[str, Any]]:
    """Every ``[[entry]]`` of the data file, in file order."""
    with resources.files("ofrf").joinpath("data", "thesis_reference.toml").open("rb") as fh:
        return tomllib.load(fh)["entry"]


ENTRIES = load_entries()
BY_ID = {e["id"]: e for e in ENTRIES}


def entry(key: str) -> dict[str, Any]:
    """The entry with id ``key``."""
    return BY_ID[key]


def entries(source: str) -> list[dict[str, Any]]:
    """The entries of one table or equation, e.g. ``"table 2.1"``, in file order."""
    return [e for e in ENTRIES if e["source"] == source]


def within_tolerance(e: dict[str, Any], value: float) -> bool:
    """Whether ``value`` lies within the entry's relative tolerance of its printed value."""
    return abs(value - e["printed"]) <= e["tolerance"] * abs(e["printed"])


def assert_verdict(e: dict[str, Any], value: float) -> None:
    """The entry's verdict follows from its tolerance: *reproduced* exactly when ``value`` is within it;
    otherwise the thesis is wrong (*source error*) or cannot be recomputed (*not reproducible*)."""
    within = within_tolerance(e, value)
    assert (e["verdict"] == "reproduced") == within, (
        f"{e['id']}: ours {value!r} is {'within' if within else 'outside'} {e['tolerance']:g} of the printed "
        f"{e['printed']!r}, but the verdict is {e['verdict']!r}")

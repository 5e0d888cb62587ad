"""TeimOrbit property files (Adams ``.rdf`` roads, ``.tir`` tyres): sections, ``KEY = value`` pairs, tables.

The format: ``$`` and ``!`` start comment lines; ``[SECTION]`` opens a section; ``KEY = value`` where the
value is a number or a quoted string; ``(NAME)`` opens a sub-block and ``{header}`` starts a table of
numbers (rows until the next section). Only plain data is read; nothing is evaluated.

Examples
--------
>>> f = parse_teim("[UNITS]\\n LENGTH = 'mm'\\n[PARAMETERS]\\n AMPLITUDE = 50\\n", source="road.rdf")
>>> f.number("PARAMETERS", "AMPLITUDE"), f.string("UNITS", "LENGTH")
(50.0, 'mm')
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ModelError

__all__ = ["TeimFile", "parse_teim", "read_teim", "LENGTH_UNITS", "ANGLE_UNITS", "FORCE_UNITS", "MASS_UNITS",
           "TIME_UNITS"]

LENGTH_UNITS = {"mm": 1e-3, "millimeter": 1e-3, "cm": 1e-2, "centimeter": 1e-2, "m": 1.0, "meter": 1.0,
                "km": 1e3, "kilometer": 1e3, "in": 0.0254, "inch": 0.0254, "ft": 0.3048, "foot": 0.3048}
"""Length unit name (lower case) → metres."""
ANGLE_UNITS = {"deg": math.pi / 180, "degree": math.pi / 180, "degrees": math.pi / 180, "rad": 1.0,
               "radian": 1.0, "radians": 1.0}
"""Angle unit name → radians."""
FORCE_UNITS = {"newton": 1.0, "n": 1.0, "kilo_newton": 1e3, "kn": 1e3, "pound_force": 4.4482216152605,
               "lbf": 4.4482216152605}
"""Force unit name → newtons."""
MASS_UNITS = {"kg": 1.0, "kilogram": 1.0, "gram": 1e-3, "g": 1e-3, "tonne": 1e3, "pound_mass": 0.45359237,
              "lbm": 0.45359237}
"""Mass unit name → kilograms."""
TIME_UNITS = {"sec": 1.0, "second": 1.0, "s": 1.0, "millisecond": 1e-3, "ms": 1e-3, "minute": 60.0,
              "hour": 3600.0}
"""Time unit name → seconds."""


@dataclass
class TeimFile:
    """A parsed TeimOrbit file.

    Attributes
    ----------
    source
        File name used in error messages.
    sections
        Section name (upper case) → key (upper case) → ``(value, line number)``; values are floats or
        strings.
    tables
        Section name → rows of numbers (the ``{…}`` tables).
    """

    source: str
    sections: dict[str, dict[str, tuple[Any, int]]] = field(default_factory=dict)
    tables: dict[str, list[list[float]]] = field(default_factory=dict)

    def _get(self, section: str, key: str) -> tuple[Any, int]:
        sec = self.sections.get(section.upper())
        if sec is None:
            raise ModelError(f"{self.source}: missing section [{section.upper()}]")
        if key.upper() not in sec:
            raise ModelError(f"{self.source}: [{section.upper()}] {key.upper()}: required field is missing")
        return sec[key.upper()]

    def has(self, section: str, key: str) -> bool:
        """Whether ``[section] key`` is present.

        Parameters
        ----------
        section, key
            Names (case-insensitive).
        """
        return key.upper() in self.sections.get(section.upper(), {})

    def number(self, section: str, key: str, default: float | None = None) -> float:
        """A numeric field (finite), or ``default`` when absent and a default is given.

        Parameters
        ----------
        section, key
            Names (case-insensitive).
        default
            Value when the field is absent (``None``: the field is required).
        """
        if default is not None and not self.has(section, key):
            return float(default)
        v, line = self._get(section, key)
        if isinstance(v, str) or not math.isfinite(v):
            raise ModelError(f"{self.source}:{line}: [{section.upper()}] {key.upper()}: expected a number, "
                             f"got {v!r}")
        return float(v)

    def string(self, section: str, key: str, default: str | None = None) -> str:
        """A string field (quotes removed), or ``default`` when absent and a default is given.

        Parameters
        ----------
        section, key
            Names (case-insensitive).
        default
            Value when the field is absent (``None``: the field is required).
        """
        if default is not None and not self.has(section, key):
            return default
        v, line = self._get(section, key)
        if not isinstance(v, str):
            raise ModelError(f"{self.source}:{line}: [{section.upper()}] {key.upper()}: expected a quoted "
                             f"string, got {v!r}")
        return v

    def unit(self, kind: str, table: dict[str, float], default: str) -> float:
        """SI factor of the file's unit of ``kind`` (``[UNITS] LENGTH`` …); an unknown unit is an error.

        Parameters
        ----------
        kind
            ``LENGTH``, ``ANGLE``, ``FORCE``, ``MASS`` or ``TIME``.
        table
            Unit name → SI factor (e.g. :data:`LENGTH_UNITS`).
        default
            Unit assumed when the file gives none.
        """
        name = self.string("UNITS", kind, default).strip().lower()
        if name not in table:
            raise ModelError(f"{self.source}: [UNITS] {kind.upper()}: unknown unit {name!r} "
                             f"(known: {', '.join(sorted(table))})")
        return table[name]


def _value(text: str, source: str, line: int) -> Any:
    t = text.strip()
    if len(t) >= 2 and t[0] == t[-1] == "'":
        return t[1:-1]
    if t.startswith("'"):
        raise ModelError(f"{source}:{line}: unterminated string {t!r}")
    try:
        return float(t)
    except ValueError:
        raise ModelError(f"{source}:{line}: expected a number or a quoted string, got {t!r}") from None


def parse_teim(text: str, *, source: str = "file") -> TeimFile:
    """Parse TeimOrbit text.

    Parameters
    ----------
    text
        File contents.
    source
        Name for error messages.

    Raises
    ------
    ModelError
        ``source:line: what`` for malformed lines, values or tables.
    """
    out = TeimFile(source)
    section: str | None = None
    in_table = False
    for n, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if not s or s.startswith("$") or s.startswith("!"):
            continue
        if s.startswith("[") and s.endswith("]"):
            section = s[1:-1].strip().upper()
            out.sections.setdefault(section, {})
            in_table = False
            continue
        if section is None:
            raise ModelError(f"{source}:{n}: content before the first [SECTION]: {s!r}")
        if s.startswith("(") and s.endswith(")"):
            in_table = False
            continue
        if s.startswith("{") and s.endswith("}"):
            in_table = True
            out.tables.setdefault(section, [])
            continue
        if "=" in s and not in_table:
            key, _, value = s.partition("=")
            key = key.strip().upper()
            if not key or not all(c.isalnum() or c == "_" for c in key):
                raise ModelError(f"{source}:{n}: invalid key {key!r}")
            out.sections[section][key] = (_value(value, source, n), n)
            continue
        if in_table:
            try:
                row = [float(x) for x in s.split()]
            except ValueError:
                if s.startswith("'"):
                    continue  # a comment string inside (COMMENTS)
                raise ModelError(f"{source}:{n}: [{section}] table: expected numbers, got {s!r}") from None
            if not all(math.isfinite(x) for x in row):
                raise ModelError(f"{source}:{n}: [{section}] table: non-finite value in {s!r}")
            out.tables[section].append(row)
            continue
        if s.startswith("'"):
            continue  # comment strings
        raise ModelError(f"{source}:{n}: expected KEY = value, got {s!r}")
    return out


def read_teim(path: str | Path) -> TeimFile:
    """Read and parse a TeimOrbit file.

    Parameters
    ----------
    path
        The file.

    Raises
    ------
    ModelError
        The file is missing, not text, or malformed (with the line number).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ModelError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise ModelError(f"{p}: is a folder") from None
    except UnicodeDecodeError:
        try:
            text = p.read_text(encoding="latin-1")
        except OSError as exc:  # pragma: no cover
            raise ModelError(f"{p}: cannot read ({exc})") from None
    return parse_teim(text, source=p.name)

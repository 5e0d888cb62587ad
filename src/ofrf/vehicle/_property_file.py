"""TeimOrbit property files (Adams ``.rdf`` roads, ``.tir`` tyres), read strictly: the only TeimOrbit parser.

The grammar: ``$`` and ``!`` start comment lines; ``[SECTION]`` opens a section; ``KEY = value`` with a
number or a ``'quoted string'``, and a trailing ``$`` or ``!`` comment after the value as Adams files write
it (``UNLOADED_RADIUS = 0.3135 $Free tyre radius``); ``(BLOCK)`` opens a sub-block and ``{header}`` starts a
table of numbers (rows until the next section or block; checked, not kept); quoted lines are comments (as
under ``(COMMENTS)``). Only plain data is read; nothing is evaluated. Strictly:

- a section or a key given twice is an error naming both lines (no last-one-wins);
- numbers are plain ASCII decimals and finite (:func:`ofrf._input.parse_number`);
- the file is read through :func:`ofrf._input.read_text` (regular files only, size limit, UTF-8; no
  Latin-1 fallback);
- the readers list the keys they know per section, so a misspelt optional key is an error, not a silent
  default, and give the sign or range of each value;
- messages name the file, line, section and key, never the file's content (no value, unit name or line).

The unit tables (:data:`LENGTH_UNITS`, :data:`ANGLE_UNITS`, :data:`FORCE_UNITS`, :data:`MASS_UNITS`,
:data:`TIME_UNITS`) map a ``[UNITS]`` name to its SI factor; :mod:`ofrf.vehicle.teim` is the public face of
this module.

Examples
--------
>>> f = parse_property_text("[UNITS]\\n LENGTH = 'mm' $ millimetres\\n[PARAMETERS]\\n AMPLITUDE = 50\\n", "road.rdf")
>>> f.number("PARAMETERS", "AMPLITUDE", scale=f.unit("LENGTH", {"mm": 1e-3}, "mm"), minimum=0.0)
0.05
>>> parse_property_text("[PARAMETERS]\\n MU = 1\\n MU = 2\\n", "road.rdf")
Traceback (most recent call last):
...
ofrf.errors.DataFileError: road.rdf:3: [PARAMETERS] MU: given twice (first on line 2)
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .._input import NumberSyntaxError, number_or_reason, numbered_lines, parse_number, read_text
from ..errors import DataFileError

__all__ = ["PROPERTY_FILE_LIMIT", "Entry", "PropertyFile", "parse_property_text", "read_property_file",
           "LENGTH_UNITS", "ANGLE_UNITS", "FORCE_UNITS", "MASS_UNITS", "TIME_UNITS"]

PROPERTY_FILE_LIMIT = 1024 * 1024
"""Largest ``.rdf`` or ``.tir`` file read, bytes (1 MiB; a sine road or a Fiala tyre file is a few kB)."""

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

_NAME = re.compile(r"[A-Za-z0-9_]{1,64}", re.ASCII)


@dataclass(frozen=True)
class Entry:
    """One ``KEY = value`` of a property file.

    Attributes
    ----------
    value
        A float or a string (quotes removed).
    line
        Line number, from 1.
    """

    value: float | str
    line: int


@dataclass
class PropertyFile:
    """A strictly parsed TeimOrbit file.

    Attributes
    ----------
    source
        File name used in messages.
    sections
        Section name (upper case) → key (upper case) → :class:`Entry`.
    section_lines
        Section name → line of its ``[SECTION]`` header.
    """

    source: str
    sections: dict[str, dict[str, Entry]] = field(default_factory=dict)
    section_lines: dict[str, int] = field(default_factory=dict)

    def where(self, section: str, key: str) -> str:
        """``file:line: [SECTION] KEY`` of a present entry, ``file: [SECTION] KEY`` of an absent one.

        Parameters
        ----------
        section, key
            Names (case-insensitive).
        """
        entry = self.sections.get(section.upper(), {}).get(key.upper())
        at = f"{self.source}:{entry.line}" if entry is not None else self.source
        return f"{at}: [{section.upper()}] {key.upper()}"

    def has(self, section: str, key: str) -> bool:
        """Whether ``[section] key`` is present.

        Parameters
        ----------
        section, key
            Names (case-insensitive).
        """
        return key.upper() in self.sections.get(section.upper(), {})

    def require_section(self, section: str) -> dict[str, Entry]:
        """The entries of a section that must be present.

        Parameters
        ----------
        section
            Name (case-insensitive).
        """
        sec = self.sections.get(section.upper())
        if sec is None:
            raise DataFileError(f"{self.source}: missing section [{section.upper()}]")
        return sec

    def _entry(self, section: str, key: str) -> Entry:
        sec = self.require_section(section)
        if key.upper() not in sec:
            raise DataFileError(f"{self.source}: [{section.upper()}] {key.upper()}: required field is missing")
        return sec[key.upper()]

    def check_keys(self, section: str, known: Iterable[str], what: str) -> None:
        """Refuse a key of ``section`` that is not in ``known`` (a misspelt optional key would be ignored).

        Parameters
        ----------
        section
            Name (case-insensitive); an absent section passes.
        known
            The accepted keys (upper case).
        what
            What the section describes, for the message (``"a sine road"``).
        """
        allowed = set(known)
        for key, entry in self.sections.get(section.upper(), {}).items():
            if key not in allowed:
                raise DataFileError(f"{self.source}:{entry.line}: [{section.upper()}] {key}: unknown key for "
                                    f"{what} (known: {', '.join(sorted(allowed))})")

    def number(self, section: str, key: str, default: float | None = None, *, scale: float = 1.0,
               minimum: float | None = None, exclusive: bool = False) -> float:
        """A numeric field times ``scale`` (to SI units), checked finite and against ``minimum``.

        Parameters
        ----------
        section, key
            Names (case-insensitive).
        default
            Value in the file's units when the field is absent (``None``: the field is required).
        scale
            Factor to SI units (> 0).
        minimum
            Smallest allowed value (``None``: any sign).
        exclusive
            ``minimum`` itself is not allowed (``> minimum`` instead of ``≥ minimum``).

        Raises
        ------
        DataFileError
            Missing required field, a string instead of a number, a value out of range or one that overflows
            in SI units (file, line, section and key; not the value).
        """
        if default is not None and not self.has(section, key):
            raw: float | str = float(default)
        else:
            raw = self._entry(section, key).value
        where = self.where(section, key)
        if isinstance(raw, str):
            raise DataFileError(f"{where}: expected a number, got a quoted string")
        value = raw * scale
        if not math.isfinite(value):
            raise DataFileError(f"{where}: too large in magnitude once converted to SI units")
        if minimum is not None and (value < minimum or (exclusive and value == minimum)):
            raise DataFileError(f"{where}: must be {'>' if exclusive else '≥'} {minimum:g}")
        return float(value)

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
        value = self._entry(section, key).value
        if not isinstance(value, str):
            raise DataFileError(f"{self.where(section, key)}: expected a quoted string, got a number")
        return value

    def unit(self, kind: str, table: Mapping[str, float], default: str) -> float:
        """SI factor of the file's ``[UNITS] kind`` (``LENGTH``, ``FORCE`` …); an unknown unit is an error.

        Parameters
        ----------
        kind
            ``LENGTH``, ``ANGLE``, ``FORCE``, ``MASS`` or ``TIME``.
        table
            Unit name (lower case) → SI factor (e.g. :data:`LENGTH_UNITS`).
        default
            Unit assumed when the file gives none.
        """
        name = self.string("UNITS", kind, default).strip().lower()
        if name not in table:
            raise DataFileError(f"{self.where('UNITS', kind)}: unknown unit (known: {', '.join(sorted(table))})")
        return table[name]

    def check_units(self) -> None:
        """Every ``[UNITS]`` entry is a known kind (``LENGTH``, ``FORCE``, ``ANGLE``, ``MASS``, ``TIME``) with a
        known unit: a misspelt kind would silently leave its default unit in force."""
        tables = {"LENGTH": LENGTH_UNITS, "FORCE": FORCE_UNITS, "ANGLE": ANGLE_UNITS, "MASS": MASS_UNITS,
                  "TIME": TIME_UNITS}
        self.check_keys("UNITS", tables, "the units")
        for kind in self.sections.get("UNITS", {}):
            self.unit(kind, tables[kind], "")


def _value(text: str, where: str) -> float | str:
    t = text.strip()
    if t.startswith("'"):
        if len(t) >= 2 and t.endswith("'"):
            return t[1:-1]
        end = t.find("'", 1)
        if end < 0:
            raise DataFileError(f"{where}: unterminated quoted string")
        rest = t[end + 1:].strip()
        if rest and rest[0] not in "$!":
            raise DataFileError(f"{where}: unexpected text after the quoted string")
        return t[1:end]
    cut = min((i for i in (t.find("$"), t.find("!")) if i >= 0), default=len(t))
    token = t[:cut].strip()
    if not token:
        raise DataFileError(f"{where}: missing value, expected a number or a quoted string")
    try:
        return number_or_reason(token)
    except NumberSyntaxError as exc:
        raise DataFileError(f"{where}: expected a number or a quoted string ({exc})") from None


def parse_property_text(text: str, source: str = "file") -> PropertyFile:
    """Parse TeimOrbit text strictly.

    Parameters
    ----------
    text
        File contents.
    source
        File name for messages.

    Raises
    ------
    DataFileError
        ``source:line: what`` for a malformed line, key, value or table row, or a section or key given twice.
    """
    out = PropertyFile(source)
    section: str | None = None
    in_table = False
    for n, raw in numbered_lines(text):
        s = raw.strip()
        if not s or s[0] in "$!":
            continue
        if s[0] == "[":
            name = s[1:-1].strip() if s.endswith("]") else ""
            if _NAME.fullmatch(name) is None:
                raise DataFileError(f"{source}:{n}: malformed [SECTION] header (letters, digits and _ in brackets)")
            section = name.upper()
            if section in out.sections:
                raise DataFileError(f"{source}:{n}: [{section}] given twice (first on line "
                                    f"{out.section_lines[section]})")
            out.sections[section] = {}
            out.section_lines[section] = n
            in_table = False
            continue
        if section is None:
            raise DataFileError(f"{source}:{n}: content before the first [SECTION]")
        if s[0] == "(" and s.endswith(")"):
            in_table = False
            continue
        if s[0] == "{" and s.endswith("}"):
            in_table = True
            continue
        if s[0] == "'":
            continue  # a comment string, e.g. under (COMMENTS)
        if in_table:
            for token in s.split():
                parse_number(token, f"{source}:{n}: [{section}] table")
            continue
        if "=" in s:
            key, _, value = s.partition("=")
            key = key.strip()
            if _NAME.fullmatch(key) is None:
                raise DataFileError(f"{source}:{n}: [{section}] invalid key (1 to 64 letters, digits and _)")
            key = key.upper()
            where = f"{source}:{n}: [{section}] {key}"
            entries = out.sections[section]
            if key in entries:
                raise DataFileError(f"{where}: given twice (first on line {entries[key].line})")
            entries[key] = Entry(_value(value, where), n)
            continue
        raise DataFileError(f"{source}:{n}: [{section}] expected KEY = value, a [SECTION] header or a comment")
    return out


def read_property_file(path: str | Path, what: str = "TeimOrbit file") -> PropertyFile:
    """Read a TeimOrbit file (at most :data:`PROPERTY_FILE_LIMIT` bytes, UTF-8) and parse it strictly.

    Parameters
    ----------
    path
        The file.
    what
        What it is, for messages (``"road file"``; default ``"TeimOrbit file"``).

    Raises
    ------
    DataFileError
        Missing, not a regular file, too large, not UTF-8 text, or malformed (with the line).
    """
    text, name = read_text(path, limit=PROPERTY_FILE_LIMIT, what=what)
    return parse_property_text(text, name)

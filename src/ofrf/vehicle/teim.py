"""TeimOrbit property files (Adams ``.rdf`` roads, ``.tir`` tyres): the public names of the strict reader.

There is one TeimOrbit parser, :mod:`ofrf.vehicle._property_file`, the one :func:`~ofrf.vehicle.roads.read_rdf`
and :func:`~ofrf.vehicle.tyre.read_tir` use; this module gives it its public names. :class:`TeimFile` is
:class:`~ofrf.vehicle._property_file.PropertyFile`, :func:`parse_teim` is
:func:`~ofrf.vehicle._property_file.parse_property_text` and :func:`read_teim` is
:func:`~ofrf.vehicle._property_file.read_property_file`: a section or key given twice is an error, numbers
are plain finite ASCII decimals, files are UTF-8 of at most
:data:`~ofrf.vehicle._property_file.PROPERTY_FILE_LIMIT` bytes, ``{…}`` tables are checked but not kept, and
messages name the file, line, section and key, never the file's content. The unit tables map a ``[UNITS]``
name (lower case) to its SI factor.

Examples
--------
>>> f = parse_teim("[UNITS]\\n LENGTH = 'mm'\\n[PARAMETERS]\\n AMPLITUDE = 50\\n", source="road.rdf")
>>> f.number("PARAMETERS", "AMPLITUDE", scale=f.unit("LENGTH", LENGTH_UNITS, "mm")), f.string("UNITS", "LENGTH")
(0.05, 'mm')
"""

from __future__ import annotations

from ._property_file import ANGLE_UNITS, FORCE_UNITS, LENGTH_UNITS, MASS_UNITS, TIME_UNITS
from ._property_file import PropertyFile as TeimFile
from ._property_file import parse_property_text as parse_teim
from ._property_file import read_property_file as read_teim

__all__ = ["TeimFile", "parse_teim", "read_teim", "LENGTH_UNITS", "ANGLE_UNITS", "FORCE_UNITS", "MASS_UNITS",
           "TIME_UNITS"]

"""What every study step shares: the spec base class and its registry, the contexts, the writer, the outcome.

A *step kind* is a pydantic spec class (one TOML ``[[step]]`` table) registered
under its ``kind``. It knows how to check itself against the study's model
before anything runs (:meth:`StepSpec.check`) and how to compute itself into
a work folder (:meth:`StepSpec.run`)::

    @register
    class HistoriesStep(StepSpec):
        kind: Literal["histories"]
        designs: list[str]

        def check(self, ctx: CheckContext) -> None: ...
        def run(self, ctx: RunContext, out: Writer) -> StepOutcome: ...

:func:`step_kinds` lists the registered classes; the study file's ``step``
list is the union of them, told apart by ``kind``.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from pydantic import field_validator

from .. import _json
from ..errors import ModelError, OfrfError
from ..status import Status
from .fields import Curve, CurveSpec, Number, Range, check_band, check_box, check_frequencies
from .models import ModelSpec, StudyExcitation
from .fields import SpecModel


__all__ = [
    "CheckContext", "Curve", "CurveSpec", "Number", "Range", "RunContext", "StepOutcome", "StepSpec", "Writer",
    "check_band", "check_box", "check_frequencies", "check_harmonic", "md_table", "register", "registered",
    "unit_suffix", "verdict",
]


# ---------------------------------------------------------------------------
# contexts
# ---------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class CheckContext:
    """What a step is checked against before anything runs.

    Attributes
    ----------
    system
        The step's model (:class:`~ofrf.model.PolynomialSystem`, ``set`` applied).
    excitation
        Its excitation (``None`` for steps that need none: GFRFs, rides, handling, component checks).
    base
        Folder of the study file (data files are relative to it).
    designs
        Names a step may refer to: the study's ``designs`` and the earlier design steps.
    """

    system: Any
    excitation: Any
    base: Path
    designs: frozenset[str]

    def check_names(self, names: Iterable[str], key: str) -> None:
        """Raise a one-line :class:`ModelError` naming ``key`` if a parameter name is unknown.

        Parameters
        ----------
        names
            Parameter names.
        key
            Key path of the names in the step (e.g. ``"space"``).
        """
        try:
            self.system.check_parameter_names(list(names))
        except OfrfError as e:
            raise ModelError(f"{key}: {e}") from None

    def check_output(self, name: str | None, key: str = "output") -> None:
        """Raise a one-line :class:`ModelError` naming ``key`` if ``name`` is not an output of the model.

        Parameters
        ----------
        name
            Output name (``None``: the model's first output, always valid).
        key
            Key path of the name in the step.
        """
        try:
            self.system.output(name)
        except OfrfError as e:
            raise ModelError(f"{key}: {e}") from None

    def check_designs(self, names: Iterable[str], key: str) -> None:
        """Raise a one-line :class:`ModelError` naming ``key`` if a design name is not known.

        Parameters
        ----------
        names
            Design names.
        key
            Key path of the names in the step (e.g. ``"designs"``).
        """
        for n in names:
            if n not in self.designs:
                raise ModelError(f"{key}: unknown design '{n}' (known: {', '.join(sorted(self.designs)) or 'none'})")

    def check_curves(self, curves: list[CurveSpec], key: str = "curve") -> None:
        """Check the names, parameters and designs of a step's curves.

        Parameters
        ----------
        curves
            The step's curves.
        key
            Key path of the curve list in the step.
        """
        seen: set[str] = set()
        for j, c in enumerate(curves):
            if c.name in seen:
                raise ModelError(f"{key}[{j}].name: another curve is already called '{c.name}'")
            seen.add(c.name)
            self.check_names(c.set, f"{key}[{j}].set")
            if c.use is not None:
                self.check_designs([c.use], f"{key}[{j}].use")


ProgressFn = Callable[[int, int], None]


def no_progress(done: int, total: int) -> None:
    """A progress hook that shows nothing.

    Parameters
    ----------
    done, total
        Work done and in all (ignored).
    """


@dataclass(frozen=True, kw_only=True)
class RunContext:
    """What a step runs with.

    Attributes
    ----------
    system, excitation, base
        As in :class:`CheckContext`; ``system`` already carries the values of the step's ``use``.
    designs
        Design name → parameter values: the study's ``designs`` and the optima of the earlier design steps.
    progress
        ``progress(done, total)``, the step's progress hook.
    """

    system: Any
    excitation: Any
    base: Path
    designs: Mapping[str, Mapping[str, float]]
    progress: ProgressFn = no_progress

    def design(self, name: str) -> dict[str, float]:
        """The parameter values of a named design.

        Parameters
        ----------
        name
            A design of the study or an earlier design step.
        """
        return dict(self.designs[name])

    def curves(self, curves: list[CurveSpec]) -> list[tuple[str, dict[str, float]]]:
        """``(name, values)`` per curve; one curve ``("model", {})`` when there are none.

        Parameters
        ----------
        curves
            The step's curves.
        """
        if not curves:
            return [("model", {})]
        return [(c.name, {**(self.design(c.use) if c.use else {}), **c.set}) for c in curves]


# ---------------------------------------------------------------------------
# shared checks and formats of the step kinds
# ---------------------------------------------------------------------------
def check_harmonic(h: int) -> None:
    """Refuse a harmonic index outside ``[0, 64]`` (one line naming ``harmonic``).

    Parameters
    ----------
    h
        The step's ``harmonic``.
    """
    if not 0 <= h <= 64:
        raise ModelError(f"harmonic: expected an integer in [0, 64], got {h}")


def unit_suffix(system: Any, output: str, *, brackets: bool = True) -> str:
    """``" (N)"`` (or ``" N"`` with ``brackets=False``) for an output's unit; ``""`` for none.

    Parameters
    ----------
    system
        The model.
    output
        One of its outputs.
    brackets
        Put the unit in parentheses (axis labels) or not (a value in a message).
    """
    u = system.output(output).unit
    if not u:
        return ""
    return f" ({u})" if brackets else f" {u}"


def verdict(published: float, ours: float, tolerance: float) -> tuple[float, str]:
    """The relative difference ``(published − ours)/ours`` and its verdict against a relative tolerance.

    Parameters
    ----------
    published
        The printed value.
    ours
        Our value.
    tolerance
        Relative tolerance of the printed value.

    Examples
    --------
    >>> verdict(102.0, 100.0, 0.01)
    (0.02, 'differs beyond tolerance')
    >>> verdict(99.5, 100.0, 0.01)[1]
    'reproduced'
    """
    diff = (published - ours) / ours
    return diff, "reproduced" if abs(diff) <= tolerance else "differs beyond tolerance"


# ---------------------------------------------------------------------------
# outcome and writer
# ---------------------------------------------------------------------------
@dataclass(kw_only=True)
class StepOutcome:
    """What a step computed.

    Attributes
    ----------
    status
        The worst status of the step's points (``converged`` when all are).
    message
        One line for the report and the terminal.
    summary
        JSON-ready key results (written to ``result.json``).
    files
        Files written in the step's folder, in report order.
    tables
        Table name → rows shown in the report.
    figures
        PNG files shown in the report.
    warnings
        Lines the report highlights (unstable regions, diverging series, …).
    """

    status: Status
    message: str
    summary: dict[str, Any]
    files: list[str] = field(default_factory=list)
    tables: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    figures: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def _fmt(v: Any, digits: int = 6) -> str:
    if isinstance(v, bool) or v is None:
        return "" if v is None else str(v)
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def md_table(rows: list[dict[str, Any]], digits: int = 6) -> str:
    """Rows (dicts) as a Markdown table.

    Parameters
    ----------
    rows
        One dict per row; the columns are the keys in first-seen order (missing cells are empty).
    digits
        Significant digits of float cells.

    Returns
    -------
    str
        The table, ending with a newline; ``""`` for no rows.

    Examples
    --------
    >>> print(md_table([{"a": 1.0, "b": "x"}, {"a": 2.5}]), end="")
    | a | b |
    |---|---|
    | 1 | x |
    | 2.5 |  |
    """
    if not rows:
        return ""
    keys = list(dict.fromkeys(k for r in rows for k in r))
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(_fmt(r.get(k), digits).replace("|", "\\|") for k in keys) + " |" for r in rows]
    return "\n".join(lines) + "\n"


class Writer:
    """Writes a step's files into its work folder and remembers them (tables, JSON, datasets, figures).

    Parameters
    ----------
    folder
        The step's (empty) work folder.
    """

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.files: list[str] = []
        self.tables: dict[str, list[dict[str, Any]]] = {}
        self.figures: list[str] = []

    def table(self, name: str, rows: list[dict[str, Any]]) -> None:
        """Write ``name.csv`` and ``name.md`` from rows (nothing for no rows); the report shows the rows.

        Parameters
        ----------
        name
            File stem.
        rows
            One dict per row; the columns are the keys in first-seen order.
        """
        if not rows:
            return
        keys = list(dict.fromkeys(k for r in rows for k in r))
        with (self.folder / f"{name}.csv").open("w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=keys, lineterminator="\n")
            w.writeheader()
            w.writerows([{k: r.get(k) for k in keys} for r in rows])
        (self.folder / f"{name}.md").write_text(md_table(rows), encoding="utf-8")
        self.files += [f"{name}.csv", f"{name}.md"]
        self.tables[name] = rows

    def json(self, name: str, data: Any) -> None:
        """Write a strict JSON file (NaN written as ``null``).

        Parameters
        ----------
        name
            File name.
        data
            JSON-ready data (numpy scalars and arrays allowed).
        """
        (self.folder / name).write_text(_json.dumps(data, indent=2) + "\n", encoding="utf-8")
        self.files.append(name)

    def dataset(self, name: str, ds: Any) -> None:
        """Write an :class:`xarray.Dataset` as NetCDF.

        Parameters
        ----------
        name
            File name.
        ds
            The dataset.
        """
        from ..solve.sweep import write_netcdf

        write_netcdf(ds, self.folder / name)
        self.files.append(name)

    def figure(self, paths: list[Path]) -> None:
        """Record figure files written into the folder (the PNGs are shown in the report).

        Parameters
        ----------
        paths
            The files, as returned by the :mod:`ofrf.report.figures` functions.
        """
        for p in paths:
            self.files.append(p.name)
            if p.suffix == ".png":
                self.figures.append(p.name)

    def outcome(self, status: Status, message: str, summary: dict[str, Any],
                warnings: list[str] | None = None) -> StepOutcome:
        """Write ``result.json`` and return the step's outcome.

        Parameters
        ----------
        status
            The step's worst point status.
        message
            One line for the report and the terminal.
        summary
            JSON-ready key results.
        warnings
            Lines the report highlights.
        """
        self.json("result.json", {"status": status.value, "message": message, **summary})
        return StepOutcome(status=status, message=message, summary=summary, files=self.files, tables=self.tables,
                           figures=self.figures, warnings=list(warnings or []))


# ---------------------------------------------------------------------------
# the spec base class and the registry
# ---------------------------------------------------------------------------
class StepSpec(SpecModel):
    """One ``[[step]]`` of a study file. Subclasses set ``kind`` (a one-value ``Literal``) and implement
    :meth:`check` and :meth:`run`.

    Attributes
    ----------
    name
        The step's name (a folder name: ASCII letters, digits, ``-``, ``_``, ``.``).
    model, set, excitation
        Overrides of the study's model, parameter values and excitation for this step.
    use
        A design whose parameter values the step's model takes (the study's ``designs`` or an earlier design
        step).
    """

    name: str
    model: str | ModelSpec | None = None
    set: dict[str, Number] = {}
    excitation: StudyExcitation | None = None
    use: str | None = None

    #: whether the step needs an excitation (a periodic input): most frequency-domain steps do
    needs_excitation: ClassVar[bool] = True
    #: whether the step runs on a vehicle model's road inputs instead (ride, handling)
    vehicle: ClassVar[bool] = False

    @field_validator("name")
    @classmethod
    def _name(cls, v: str) -> str:
        if not v or not all(c.isascii() and (c.isalnum() or c in "-_.") for c in v) or v.startswith("."):
            raise ValueError("expected a name of ASCII letters, digits, '-', '_' or '.' (used as a folder name), "
                             f"got {v[:40]!r}")
        if len(v) > 64:
            raise ValueError(f"a step name is at most 64 characters (it names a folder), got {len(v)}")
        return v

    def design_names(self) -> list[str]:
        """Every design the step refers to (its ``use``, its curves' and its design lists'), in order."""
        names = [self.use] if self.use else []
        names += [c.use for c in getattr(self, "curve", []) if c.use]
        names += list(getattr(self, "designs", []))
        return list(dict.fromkeys(names))

    def data_files(self, base: Path) -> list[Path]:
        """The data files the step reads besides its model (a road profile, a tyre file): their contents
        enter the step's cache key and the manifest's inputs.

        Parameters
        ----------
        base
            Folder of the study file.
        """
        return []

    def check(self, ctx: CheckContext) -> None:
        """Check everything the step names against its model before anything runs.

        Parameters
        ----------
        ctx
            The step's model, excitation, folder and the designs it may name.

        Raises
        ------
        ModelError
            One line whose message starts with the offending key.
        """
        raise NotImplementedError  # pragma: no cover - every registered kind implements it

    def run(self, ctx: RunContext, out: Writer) -> StepOutcome:
        """Compute the step into ``out``'s folder.

        Parameters
        ----------
        ctx
            The step's model (with its ``use`` applied), excitation, folder, designs and progress hook.
        out
            The writer of its work folder.

        Returns
        -------
        StepOutcome
        """
        raise NotImplementedError  # pragma: no cover - every registered kind implements it


_REGISTRY: dict[str, type[StepSpec]] = {}


def register(cls: type[StepSpec]) -> type[StepSpec]:
    """Class decorator: make a step kind known to study files (its ``kind`` literal names it)."""
    kind = cls.model_fields["kind"].annotation.__args__[0]
    if kind in _REGISTRY and _REGISTRY[kind] is not cls:
        raise ValueError(f"step kind {kind!r} registered twice")
    _REGISTRY[kind] = cls
    return cls


def registered() -> dict[str, type[StepSpec]]:
    """The step kinds registered so far, kind → spec class (see :func:`ofrf.studies.step_kinds`)."""
    return dict(_REGISTRY)

"""Docstring examples run as tests; every public name has a docstring."""

from __future__ import annotations

import doctest
import importlib
import importlib.util
import inspect
import pkgutil

import pytest

import ofrf

MODULES = sorted(
    m.name for m in pkgutil.walk_packages(ofrf.__path__, "ofrf.") if not m.name.endswith("__main__")
)


def _has_examples(name: str) -> bool:
    spec = importlib.util.find_spec(name)
    return spec is not None and spec.origin is not None and ">>>" in open(spec.origin, encoding="utf-8").read()


#: the modules whose docstrings hold examples (the others have nothing for doctest to run)
EXAMPLE_MODULES = [m for m in MODULES if _has_examples(m)]


@pytest.mark.parametrize("name", EXAMPLE_MODULES)
def test_doctests(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0


def _numpydoc_parameters(doc: str) -> set[str]:
    """Names listed in the ``Parameters`` / ``Other Parameters`` / ``Attributes`` sections of a numpydoc text."""
    lines = doc.splitlines()
    names: set[str] = set()
    section = None
    for i, line in enumerate(lines):
        underline = i + 1 < len(lines) and lines[i + 1].strip() and set(lines[i + 1].strip()) == {"-"}
        if underline and line.strip():
            section = line.strip()
            continue
        if section in ("Parameters", "Other Parameters", "Attributes") and line and not line[0].isspace() \
                and set(line.strip()) != {"-"}:
            for name in line.split(" : ")[0].split(","):
                names.add(name.strip().lstrip("*"))
    return names


def _public_callables():
    """(qualified name, function or class) for every name in a module's ``__all__`` and every public method or
    property of those classes; the CLI is left out (its docstrings are the ``--help`` text)."""
    seen = set()
    for name in MODULES:
        if name.startswith("ofrf.cli"):
            continue
        module = importlib.import_module(name)
        for n in getattr(module, "__all__", []):
            obj = getattr(module, n)
            if n.startswith("__") or id(obj) in seen or not (inspect.isclass(obj) or inspect.isfunction(obj)):
                continue
            seen.add(id(obj))
            yield f"{name}.{n}", obj, False
            if inspect.isclass(obj):
                for mn, m in vars(obj).items():
                    if mn.startswith("_"):
                        continue
                    if isinstance(m, property):
                        yield f"{name}.{n}.{mn}", m.fget, True
                    elif isinstance(m, classmethod | staticmethod) or inspect.isfunction(m):
                        yield f"{name}.{n}.{mn}", getattr(m, "__func__", m), False


def test_every_public_name_has_a_numpydoc_docstring():
    """A docstring on every public class, function, method and property; every parameter of a public function
    or method listed in a numpydoc ``Parameters`` section."""
    problems = []
    for qual, f, is_property in _public_callables():
        doc = inspect.getdoc(f) or ""
        if not doc.strip():
            problems.append(f"{qual}: no docstring")
            continue
        if is_property or not inspect.isfunction(f):
            continue
        params = [p for p in inspect.signature(f).parameters if p not in ("self", "cls")]
        missing = [p for p in params if p not in _numpydoc_parameters(doc)]
        if missing:
            problems.append(f"{qual}: not in its Parameters section: {', '.join(missing)}")
    assert not problems, "\n".join(problems)


def test_public_names_documented():
    missing = []
    for name in ofrf.__all__:
        obj = getattr(ofrf, name)
        if name.startswith("__"):
            continue
        if not (getattr(obj, "__doc__", None) or "").strip():
            missing.append(name)
    assert not missing, missing


def test_tutorial_runs_as_a_doctest(monkeypatch):
    """docs/tutorial.md: every code block runs and prints what the text shows."""
    from .conftest import ROOT

    monkeypatch.chdir(ROOT)  # the tutorial reads examples/ relative to the repository
    result = doctest.testfile(str(ROOT / "docs" / "tutorial.md"), module_relative=False,
                              optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 30 and result.failed == 0

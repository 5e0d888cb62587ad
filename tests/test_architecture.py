"""The package's architecture, checked on its source: no import loop, layers that only look down, no private
name imported across subpackages, and no block of code duplicated between modules.

Every import counts: function-local ones, and those under ``if TYPE_CHECKING:`` (annotations only) too.
"""

from __future__ import annotations

import ast
import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import ofrf

SRC = Path(ofrf.__file__).resolve().parent

#: the layers, bottom to top (docs/architecture.md); a module may import its own subpackage and lower layers
LAYERS: list[tuple[str, ...]] = [
    ("ofrf", "ofrf.status", "ofrf.errors", "ofrf._arrays", "ofrf._json", "ofrf._limits", "ofrf._input",
     "ofrf._threads", "ofrf._monomials", "ofrf._jit", "ofrf.report.notebook", "ofrf.report.figures", "ofrf.report.html",
     "ofrf.report", "ofrf.compute"),
    ("ofrf.model",),
    ("ofrf.excitation",),
    ("ofrf.files",),
    ("ofrf.solve",),
    ("ofrf.surrogate",),
    ("ofrf.volterra",),
    ("ofrf.ofrf_fit",),
    ("ofrf.components",),
    ("ofrf.vehicle",),
    ("ofrf.design",),
    ("ofrf.studies",),
    ("ofrf.cli", "ofrf.__main__"),
]

#: the package's shared private modules (layer 0): every subpackage may use them
SHARED_PRIVATE = {"ofrf._arrays", "ofrf._json", "ofrf._limits", "ofrf._input", "ofrf._threads", "ofrf._monomials", "ofrf._jit"}


def _modules() -> dict[str, Path]:
    out = {}
    for p in SRC.rglob("*.py"):
        parts = list(p.relative_to(SRC.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


MODULES = _modules()


def _imports(module: str) -> list[tuple[str, str, int]]:
    """``(imported module, imported name or "", line)`` for every import of ``module`` (annotation-only ones too)."""
    path = MODULES[module]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "ofrf":
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                out.append((sub, "", node.lineno) if sub in MODULES else (target, alias.name, node.lineno))
        elif isinstance(node, ast.Import):
            out += [(a.name, "", node.lineno) for a in node.names if a.name.split(".")[0] == "ofrf"]
    return out


def _graph() -> dict[str, set[str]]:
    graph = {}
    for m in MODULES:
        deps = set()
        for target, _, _ in _imports(m):
            while target not in MODULES and "." in target:
                target = target.rsplit(".", 1)[0]
            if target != m:
                deps.add(target)
        graph[m] = deps
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out = []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def _layer(module: str) -> int:
    best, depth = None, -1
    for i, names in enumerate(LAYERS):
        for n in names:
            if (module == n or module.startswith(n + ".")) and n.count(".") > depth and n != "ofrf":
                best, depth = i, n.count(".")
    if best is None and module == "ofrf":
        return 0
    if best is None:
        raise AssertionError(f"{module}: not in any layer of LAYERS (add it)")
    return best


def _subpackage(module: str) -> str:
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 else parts[0]


def test_the_cycle_finder_finds_a_loop():
    """(the checks below would pass vacuously with a broken finder)"""
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_the_layer_order():
    """(what the checks below compare: a planted upward import would be flagged)"""
    assert _layer("ofrf.status") < _layer("ofrf.model.system") < _layer("ofrf.excitation.signals") \
        < _layer("ofrf.files.model_file") < _layer("ofrf.solve.api") < _layer("ofrf.surrogate") \
        < _layer("ofrf.volterra.gfrfs") < _layer("ofrf.ofrf_fit.fit") < _layer("ofrf.components.damper") \
        < _layer("ofrf.vehicle.ride") < _layer("ofrf.design.optimizer") < _layer("ofrf.studies.runner") \
        < _layer("ofrf.cli")
    assert _layer("ofrf.report.figures") == 0 and _subpackage("ofrf.solve._kernels") == "ofrf.solve"


def test_no_import_cycle():
    cycles = _cycles(_graph())
    assert not cycles, "import loops: " + "; ".join(" ↔ ".join(c) for c in cycles)


def test_every_module_has_a_layer():
    for m in MODULES:
        _layer(m)


def test_layers_only_look_down():
    bad = []
    for m in MODULES:
        for target, _, line in _imports(m):
            while target not in MODULES and "." in target:
                target = target.rsplit(".", 1)[0]
            if target == "ofrf" or _subpackage(target) == _subpackage(m):
                continue
            if _layer(target) > _layer(m):
                bad.append(f"{m}:{line} imports {target} (layer {_layer(target)} > {_layer(m)})")
    assert not bad, "\n".join(bad)


def test_no_private_name_crosses_a_subpackage():
    bad = []
    for m in MODULES:
        for target, name, line in _imports(m):
            if target in SHARED_PRIVATE or _subpackage(target) == _subpackage(m):
                continue
            private_module = any(part.startswith("_") and not part.startswith("__") for part in target.split("."))
            if private_module or (name.startswith("_") and not name.startswith("__")):
                bad.append(f"{m}:{line} imports {target}{'.' + name if name else ''}")
    assert not bad, "\n".join(bad)


#: the modules the architecture issue named as sharing code; a duplicated block among them fails
DUPLICATE_SCOPE = ["studies", "cli", "files", "surrogate.py", "volterra", "ofrf_fit", "design", "solve",
                   "excitation", "vehicle", "model"]


@pytest.mark.skipif(importlib.util.find_spec("pylint") is None, reason="pylint is not installed (the test extra)")
def test_no_duplicated_code_block():
    """pylint's duplicate-code check (at least 6 similar lines, comments, docstrings and imports ignored)."""
    paths = [str(SRC / p) for p in DUPLICATE_SCOPE if (SRC / p).exists()]
    cmd = [sys.executable, "-m", "pylint", "--disable=all", "--enable=duplicate-code", "--min-similarity-lines=6",
           "--ignore-comments=y", "--ignore-docstrings=y", "--ignore-imports=y", "--ignore-signatures=y",
           "--score=n", "--jobs=1", *paths]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=SRC.parent)
    assert res.returncode == 0, res.stdout[-6000:] + res.stderr[-2000:]


def test_pylint_finds_a_planted_duplicate(tmp_path):
    """The duplicate check can fail: two files sharing a block are reported."""
    if importlib.util.find_spec("pylint") is None or shutil.which(sys.executable) is None:
        pytest.skip("pylint is not installed (the test extra)")
    block = "\n".join(f"    x{i} = y * {i} + {i * i}" for i in range(8))
    for name in ("a.py", "b.py"):
        (tmp_path / name).write_text(f"def f{name[0]}(y):\n{block}\n    return x7\n")
    cmd = [sys.executable, "-m", "pylint", "--disable=all", "--enable=duplicate-code", "--min-similarity-lines=6",
           "--score=n", str(tmp_path / "a.py"), str(tmp_path / "b.py")]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert res.returncode != 0 and "Similar lines" in res.stdout


#: dataclasses with more than five fields that may still be built by position, "module.Class"
POSITIONAL_DATACLASSES = {
    # the model classes: positional construction is their documented API
    "ofrf.model.system.Term", "ofrf.model.system.Input", "ofrf.model.system.Output",
    "ofrf.model.system.PolynomialSystem", "ofrf.model.numeric.NumericSystem", "ofrf.model.expr._Size",
}


def _dataclass_call(cls: ast.ClassDef) -> ast.expr | None:
    """The ``@dataclass`` / ``@dataclass(...)`` / ``@dataclasses.dataclass(...)`` decorator of ``cls``, if any."""
    for d in cls.decorator_list:
        f = d.func if isinstance(d, ast.Call) else d
        if (f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None) == "dataclass":
            return d
    return None


def _is_kw_only_marker(annotation: ast.expr) -> bool:
    text = annotation.value if isinstance(annotation, ast.Constant) else ast.unparse(annotation)
    return str(text) in ("KW_ONLY", "dataclasses.KW_ONLY")


def _positional_dataclasses(tree: ast.AST) -> list[tuple[str, int]]:
    """``(class name, fields)`` of every dataclass in ``tree`` with more than five fields (``ClassVar`` left out)
    that neither passes ``kw_only=True`` nor has a ``_: KW_ONLY`` marker."""
    out = []
    for cls in (n for n in ast.walk(tree) if isinstance(n, ast.ClassDef)):
        deco = _dataclass_call(cls)
        if deco is None:
            continue
        kw_only = isinstance(deco, ast.Call) and any(
            k.arg == "kw_only" and isinstance(k.value, ast.Constant) and k.value.value is True for k in deco.keywords)
        anns = [b.annotation for b in cls.body if isinstance(b, ast.AnnAssign) and isinstance(b.target, ast.Name)]
        marker = any(_is_kw_only_marker(a) for a in anns)
        n = sum(1 for a in anns if not _is_kw_only_marker(a) and "ClassVar" not in ast.unparse(a))
        if n > 5 and not (kw_only or marker):
            out.append((cls.name, n))
    return out


def test_the_dataclass_check_finds_a_positional_class():
    """(the check below would pass vacuously with a broken finder)"""
    fields = "\n".join(f"    f{i}: int" for i in range(6))
    five = "\n".join(f"    f{i}: int" for i in range(5))
    src = (f"@dataclass(frozen=True)\nclass A:\n{fields}\n"
           f"@dataclasses.dataclass(frozen=True, kw_only=True)\nclass B:\n{fields}\n"
           f"@dataclass\nclass C:\n    f: int\n    _: KW_ONLY\n{fields}\n"
           f"@dataclass\nclass D:\n{five}\n    n: ClassVar[int] = 0\n"
           f"@dataclass\nclass E:\n    f: int\n    n: ClassVar[int] = 0\n{fields}\n")
    assert _positional_dataclasses(ast.parse(src)) == [("A", 6), ("E", 7)]


def test_dataclasses_with_many_fields_are_keyword_only():
    """A dataclass with more than five fields is built by keyword (``kw_only=True`` or a ``KW_ONLY`` marker), so
    that two arguments of one type cannot be swapped silently; exemptions are listed in POSITIONAL_DATACLASSES."""
    found = {f"{m}.{name}": n for m, p in MODULES.items()
             for name, n in _positional_dataclasses(ast.parse(p.read_text(encoding="utf-8")))}
    bad = [f"{k}: {n} fields, positional (add kw_only=True)" for k, n in sorted(found.items())
           if k not in POSITIONAL_DATACLASSES]
    assert not bad, "\n".join(bad)
    stale = sorted(POSITIONAL_DATACLASSES - set(found))
    assert not stale, "no longer positional or gone (remove from POSITIONAL_DATACLASSES): " + ", ".join(stale)

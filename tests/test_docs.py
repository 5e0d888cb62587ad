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


# ---------------------------------------------------------------------------
# the documentation site (Sphinx) and the README
# ---------------------------------------------------------------------------
_SPHINX_MISSING = [m for m in ("sphinx", "myst_parser", "numpydoc") if importlib.util.find_spec(m) is None]


@pytest.fixture(scope="module")
def built_docs(tmp_path_factory):
    """docs/ built by ``python -m sphinx -W --keep-going -b html`` into a temporary folder (the built site)."""
    import subprocess
    import sys

    from .conftest import ROOT

    if _SPHINX_MISSING:
        pytest.skip(f"the docs extra is not installed ({', '.join(_SPHINX_MISSING)} missing: "
                    "pip install -e '.[docs]' or make docs)")
    out = tmp_path_factory.mktemp("docs") / "html"
    run = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q",
                          str(ROOT / "docs"), str(out)], capture_output=True, text=True, timeout=1800)
    return out, run


def test_docs_build_without_warnings(built_docs):
    """Every page, and every docstring of the API reference, builds with warnings treated as errors."""
    out, run = built_docs
    assert run.returncode == 0, (run.stdout + run.stderr)[-6000:]
    assert "WARNING" not in run.stderr and "ERROR" not in run.stderr, run.stderr[-6000:]
    for page in ("index", "installation", "tutorial", "cli", "input-files", "method", "architecture",
                 "verification", "performance", "api/index", "api/ofrf", "api/solve", "api/model"):
        assert (out / f"{page}.html").is_file(), page


def _links(dom: str) -> list[str]:
    """The ``href`` of every ``<a>`` in an HTML text."""
    from html.parser import HTMLParser

    class Links(HTMLParser):
        def __init__(self) -> None:
            super().__init__()
            self.hrefs: list[str] = []

        def handle_starttag(self, tag, attrs):
            if tag == "a":
                self.hrefs += [v for k, v in attrs if k == "href" and v]

    parser = Links()
    parser.feed(dom)
    return parser.hrefs


def test_docs_render_in_a_browser(built_docs, tmp_path):
    """The built index renders in headless Chromium: its title, a link to every API page that resolves to a
    built file with the module's documentation, and no JavaScript error on the index or an API page."""
    from .conftest import render_in_browser
    from .helpers import browser_console

    out, run = built_docs
    assert run.returncode == 0, (run.stdout + run.stderr)[-3000:]
    dom = render_in_browser(out / "index.html", tmp_path / "index.png", height=1200)
    assert "<title>ofrf" in dom and "The pages" in dom
    assert (tmp_path / "index.png").stat().st_size > 1000  # a screenshot was drawn
    api = out / "api" / "index.html"
    api_dom = render_in_browser(api, tmp_path / "api.png", height=1200)
    pages = sorted({h.split("#")[0] for h in _links(api_dom) if not h.startswith(("http", "#", "..", "mailto"))
                    and h.split("#")[0].endswith(".html") and h.split("#")[0] != "index.html"})
    assert {"ofrf.html", "model.html", "solve.html", "volterra.html"} <= set(pages), pages
    for page in pages:
        target = (api.parent / page).resolve()
        assert target.is_file(), page
        module = "ofrf" if page == "ofrf.html" else f"ofrf.{page[:-5]}"
        assert f'id="module-{module}"' in target.read_text(encoding="utf-8") or page == "ofrf.html", page
    for page in (out / "index.html", out / "api" / "solve.html"):
        _, console = browser_console(page, tmp_path / "console-profile")
        errors = [m for m in console if "Uncaught" in m or "rror" in m]
        assert not errors, errors


def test_verification_page_is_generated_from_the_data_file():
    """docs/verification.md holds the table written from ofrf/data/thesis_reference.toml (the docs build
    rewrites it; the committed page must match, so GitHub shows the same table)."""
    import sys

    from .conftest import ROOT

    sys.path.insert(0, str(ROOT / "docs" / "_ext"))
    try:
        import ofrf_docs
    finally:
        sys.path.remove(str(ROOT / "docs" / "_ext"))
    page = (ROOT / "docs" / "verification.md").read_text(encoding="utf-8")
    table = ofrf_docs.verification_table(ofrf_docs.load_reference())
    assert f"{ofrf_docs.BEGIN}\n\n{table}\n{ofrf_docs.END}" in page, "run: python docs/_ext/ofrf_docs.py"
    n = len(ofrf_docs.load_reference()["entry"])
    assert table.count("\n| ") == n and f"{n} entries:" in table


def _forbidden() -> tuple[str, ...]:
    """The paths of the specification folder beside the repository, spelt so this file does not contain them."""
    return ("." * 2 + "/" + "shared", "/" + "work" + "/" + "shared")


def test_readme_is_short_and_for_users():
    """README.md: under 10 kB, set-up is exactly ``make demo`` and ``make test`` (plus ``make docs`` named
    for the documentation), links to the docs pages that exist, no path outside the repository."""
    import re

    from .conftest import ROOT

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.encode("utf-8")) < 10_000
    setup = text.split("## Set-up", 1)[1].split("\n## ", 1)[0]
    block = setup.split("```", 2)[1].split("\n", 1)[1]
    commands = [line.split("#")[0].strip() for line in block.splitlines() if line.split("#")[0].strip()]
    assert commands == ["make demo", "make test"], commands
    assert "make docs" in setup
    assert not any(p in text for p in _forbidden())
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text)
    local = [ln for ln in links if not ln.startswith(("http://", "https://"))]
    assert "CHANGELOG.md" in local and any(ln.startswith("docs/") for ln in local)
    for link in local:
        assert (ROOT / link).exists(), link


def test_no_path_outside_the_repository():
    """Nothing in src/, tests/, docs/, examples/ or the README names the specification folder beside the
    repository: the package and its tests read only what ships with them."""
    from .conftest import ROOT

    skip_dirs = {"_build", "__pycache__", ".hypothesis"}
    files = [ROOT / "README.md"]
    for top in ("src", "tests", "docs", "examples"):
        files += [p for p in (ROOT / top).rglob("*") if p.is_file()
                  and not any(part in skip_dirs or part.endswith(".egg-info") for part in p.parts)]
    hits = []
    for path in files:
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            if any(p in line for p in _forbidden()):
                hits.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()[:100]}")
    assert not hits, "\n".join(hits)

"""Installed as a user installs it: the wheel carries the thesis studies and their data, and the main jobs run
from an empty folder, outside any checkout."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

from ofrf.studies.reproduce import THESIS_STUDY_FILES

from .conftest import render_in_browser

from .conftest import ROOT

DATA = ("eberhard1999_comfort_damper.csv", "thesis_fiala.tir", "thesis_reference.toml", "thesis_sine_road.rdf")


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> tuple[Path, Path]:
    """A wheel built from this tree and installed into a fresh virtual environment; returns its Python and
    an empty working folder. The environment sees this one's dependencies (numpy, numba, …) through a path
    entry, but not this one's ofrf: the editable install's hook is a ``.pth`` file, which Python reads only
    in a site folder, not in a folder a path entry adds."""
    base = tmp_path_factory.mktemp("install")
    # (built from a copy of the tracked files: an in-tree build would leave build/ and *.egg-info behind)
    tree = base / "tree"
    for name in subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                               check=True).stdout.splitlines():
        src, dst = ROOT / name, tree / name
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_symlink():
            dst.symlink_to(os.readlink(src))
        elif src.is_file():
            shutil.copy2(src, dst)
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(base / "dist"),
                            str(tree)], capture_output=True, text=True, timeout=600)
    if build.returncode != 0 and "network" in (build.stderr + build.stdout).lower():  # pragma: no cover
        pytest.skip("the wheel's build requirements could not be fetched (no network)")
    assert build.returncode == 0, build.stderr[-2000:]
    wheel = next((base / "dist").glob("ofrf-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    missing = [n for n in (*(f"ofrf/data/studies/{f}" for f in THESIS_STUDY_FILES),
                           *(f"ofrf/data/{f}" for f in DATA)) if n not in names]
    assert not missing, f"not in the wheel: {missing}"
    venv = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = venv / ("Scripts" if os.name == "nt" else "bin") / "python"
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True).stdout.strip())
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--quiet", "--target", str(site), str(wheel)],
                   check=True, timeout=300)
    (site / "_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n", encoding="utf-8")
    empty = base / "empty"
    empty.mkdir()
    return python, empty


def _ofrf(installed: tuple[Path, Path], *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    python, cwd = installed
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "OFRF_KERNELS")}
    return subprocess.run([str(python), "-m", "ofrf", *args], capture_output=True, text=True, cwd=cwd, env=env,
                          timeout=timeout)


def test_the_installed_package_is_the_wheel_and_ships_its_study_files(installed):
    python, cwd = installed
    code = ("import json, ofrf; from ofrf.studies import load_study, thesis_studies; d = thesis_studies(); "
            "[load_study(d / n) for n in ('thesis_chapter2.toml', 'thesis_chapter3.toml', 'thesis_chapter4.toml')]; "
            "print(json.dumps([ofrf.__file__, str(d)]))")
    res = subprocess.run([str(python), "-c", code], capture_output=True, text=True, cwd=cwd, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    package, studies = json.loads(res.stdout)
    venv = python.parent.parent
    assert Path(package).is_relative_to(venv) and Path(studies).is_relative_to(venv)
    assert not Path(package).is_relative_to(ROOT)


def test_the_demo_runs_from_an_empty_folder_of_a_plain_install(installed):
    res = _ofrf(installed, "demo", "--json")
    assert res.returncode == 0, res.stderr[-2000:]
    rows = json.loads(res.stdout)
    assert [r["damper"] for r in rows][:1] == ["linear"] and all(r["status"] == "converged" for r in rows)


@pytest.mark.slow
def test_the_thesis_is_reproduced_from_an_empty_folder_of_a_plain_install(installed):
    res = _ofrf(installed, "reproduce", "thesis", "--out", "report", "--json", timeout=3600)
    assert res.returncode in (0, 1), res.stderr[-2000:]  # (1: some thesis designs have unstable orbits)
    summary = json.loads(res.stdout)
    report = installed[1] / summary["report"]  # (relative to the folder the command ran in)
    assert report.is_file() and report.resolve().is_relative_to(installed[1].resolve())
    text = report.read_text(encoding="utf-8")
    assert "reference-results.md" not in text and "spec/" not in text  # (no path outside the install)
    assert summary["verdicts"].get("reproduced", 0) >= 25
    # rendered as a reader sees it: the summary line, every section with its table, the figures loaded
    dom = render_in_browser(report, installed[1] / "report.png", height=6000)
    assert summary["summary"] in dom
    for title in ("Thesis values against ours", "Chapter 2 — verified optimum of M1", "Chapter 3 — realisability",
                  "Chapter 4 — handling", "Beyond the thesis"):
        assert title in dom, title
    assert dom.count("<table") >= 8 and "spec/" not in dom and "file://" not in dom

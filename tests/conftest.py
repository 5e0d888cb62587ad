"""Shared fixtures and helpers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def rel_err(a, b) -> float:
    """max |a - b| / max |b| (arrays, complex allowed)."""
    a = np.asarray(a)
    b = np.asarray(b)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.fixture(scope="session")
def m2():
    from ofrf.model import quarter_car_1dof

    return quarter_car_1dof()


@pytest.fixture(scope="session")
def m1_ab():
    from ofrf.model import sdof_nondimensional

    return sdof_nondimensional(form="ab")


@pytest.fixture(scope="session")
def two_dof():
    """Body on a nonlinear suspension over a wheel on a tyre (2 dofs, relative coordinate)."""
    from .helpers import two_dof_system

    return two_dof_system()


def render_in_browser(html: Path, shot: Path, *, height: int = 2400) -> str:
    """Render ``html`` in headless Chromium: write a screenshot to ``shot`` and return the DOM after load.

    Skips the test, saying why, when no Chromium is installed (``make test`` installs Debian's where it
    can: packages chromium and chromium-driver).
    """
    import shutil
    import subprocess

    browser = next((b for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)
    if browser is None:
        pytest.skip("Chromium not installed (Debian: apt install chromium chromium-driver; make test does it "
                    "where apt-get is usable): the report was not rendered")
    flags = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={shot.parent / 'chromium-profile'}", f"--window-size=1200,{height}"]
    subprocess.run([*flags, f"--screenshot={shot}", html.as_uri()], check=True, timeout=120, capture_output=True)
    dom = subprocess.run([*flags, "--dump-dom", html.as_uri()], check=True, timeout=120, capture_output=True,
                         text=True).stdout
    return dom


def run_cli(monkeypatch, capsys, *args):
    """Run ``ofrf ARGS`` in-process: ``(exit code, stdout, stderr)``."""
    import sys

    from ofrf.cli import main

    monkeypatch.setattr(sys, "argv", ["ofrf", *args])
    with pytest.raises(SystemExit) as info:
        main()
    out, err = capsys.readouterr()
    return info.value.code, out, err

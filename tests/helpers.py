"""Test models not (yet) provided by the library's builders."""

from __future__ import annotations


def two_dof_system():
    """Body on a nonlinear suspension over a wheel on a tyre (2 dofs, relative coordinate, even and odd terms)."""
    from ofrf.model import Coordinate, Input, Output, Parameter, PolynomialSystem, Term

    return PolynomialSystem(
        dofs=("zs", "zu"),
        mass=[["ms", 0], [0, "mu"]],
        damping=[["cs", "-cs"], ["-cs", "cs"]],
        stiffness=[["ks", "-ks"], ["-ks", "ks + kt"]],
        coordinates=(Coordinate("stroke", {"zs": 1, "zu": -1}),),
        inputs=(Input("zr", kind="displacement", forcing={"zu": "kt"}),),
        terms=(
            Term("a", velocity={"stroke": 2}, name="damper"),
            Term("b", velocity={"stroke": 3}, name="damper"),
            Term("k3", displacement={"stroke": 3}, name="spring"),
        ),
        outputs=(
            Output("body_acceleration", acceleration={"zs": 1}, unit="m/s^2"),
            Output("stroke", displacement={"zs": 1, "zu": -1}, unit="m"),
            Output("tyre_force", displacement={"zu": "-kt"}, input={"zr": "kt"}, unit="N"),
            Output("suspension_force", displacement={"zs": "ks", "zu": "-ks"}, velocity={"zs": "cs", "zu": "-cs"},
                   terms={"damper": 1, "spring": 1}, unit="N"),
        ),
        parameters=(
            Parameter("ms", 290.0), Parameter("mu", 40.0), Parameter("ks", 16812.0), Parameter("cs", 900.0),
            Parameter("kt", 190000.0), Parameter("a", 800.0), Parameter("b", 1500.0), Parameter("k3", 2.0e6),
        ),
        name="2-dof quarter car",
    )


# ---------------------------------------------------------------------------
# fuzzing: "a value or a one-line OfrfError, within a time bound"
# ---------------------------------------------------------------------------
class TooSlow(AssertionError):
    """Raised by :func:`time_limit` when the body runs too long (a hang fails the test, not the suite)."""



def mixed_term_system():
    """Two dofs, a relative coordinate, and terms mixing displacement and velocity powers (degree 3)."""
    from ofrf.model import Coordinate, Input, Output, Parameter, PolynomialSystem, Term

    return PolynomialSystem(
        dofs=("p", "q"),
        mass=[[2.0, 0.1], [0.1, 1.0]],
        damping=[[0.3, -0.1], [-0.1, 0.2]],
        stiffness=[[3.0, -1.0], [-1.0, 2.0]],
        coordinates=(Coordinate("r", {"p": 1, "q": -1}),),
        inputs=(Input("u", forcing={"p": 1.0}),),
        terms=(
            Term("k2", displacement={"r": 2}, name="t1"),
            Term("c3", velocity={"r": 3}, name="t2"),
            Term("x", velocity={"p": 2}, displacement={"q": 1}, acts_on={"p": 1.0, "q": 0.5}, name="t3"),
            Term("y", velocity={"r": 1}, displacement={"p": 2}, acts_on="r", name="t4"),
        ),
        outputs=(Output("p", displacement={"p": 1}),),
        parameters=(Parameter("k2", 0.7), Parameter("c3", 0.4), Parameter("x", -0.3), Parameter("y", 0.9)),
    )

def time_limit(seconds: float = 2.0):
    """Context manager: fail when the body takes longer than ``seconds`` (SIGALRM, main thread)."""
    import signal
    from contextlib import contextmanager

    @contextmanager
    def limit():
        def on_alarm(signum, frame):
            raise TooSlow(f"took longer than {seconds} s")

        old = signal.signal(signal.SIGALRM, on_alarm)
        signal.setitimer(signal.ITIMER_REAL, seconds)
        try:
            yield
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)

    return limit()


def value_or_ofrf_error(call, seconds: float = 5.0):
    """``call()``'s value, or ``None`` when it raised an OfrfError with a one-line message; any other
    exception, a multi-line message or more than ``seconds`` fails."""
    from ofrf.errors import OfrfError

    with time_limit(seconds):
        try:
            return call()
        except OfrfError as exc:
            msg = str(exc)
            assert msg and len(msg.splitlines()) == 1 and "\n" not in msg, repr(msg)
            return None


def assert_fifo_refused(read, fifo) -> None:
    """``read(fifo)`` must refuse a FIFO at ``fifo`` (created here) with "not a regular file", without blocking."""
    import os
    import threading

    import pytest

    from ofrf.errors import OfrfError

    os.mkfifo(fifo)
    box: list = []

    def attempt() -> None:
        try:
            read(fifo)
            box.append(None)
        except BaseException as exc:  # noqa: BLE001 - handed to the main thread
            box.append(exc)

    t = threading.Thread(target=attempt, daemon=True)
    t.start()
    t.join(10.0)
    if t.is_alive():  # unblock the reader before failing
        with open(fifo, "w"):
            pass
        pytest.fail("reading a FIFO blocked")
    assert isinstance(box[0], OfrfError) and "not a regular file" in str(box[0])


# ---------------------------------------------------------------------------
# headless Chromium: the console of a rendered page
# ---------------------------------------------------------------------------
def browser_console(html, profile) -> tuple[str, list[str]]:
    """Load ``html`` (a path) in headless Chromium: ``(DOM after load, console messages)``.

    The console messages are those Chromium logs as ``CONSOLE`` lines (``console.log``/``error`` calls and
    uncaught exceptions, e.g. ``"Uncaught ReferenceError: …"``). ``profile`` is a folder for the browser's
    profile. Raises ``FileNotFoundError`` when no Chromium is installed (callers skip, as
    ``tests.conftest.render_in_browser`` does).
    """
    import shutil
    import subprocess
    from pathlib import Path

    browser = next((b for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)
    if browser is None:
        raise FileNotFoundError("no Chromium installed")
    run = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                          "--no-first-run", "--disable-background-networking", "--disable-component-update",
                          "--disable-sync", f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0",
                          "--dump-dom", Path(html).resolve().as_uri()],
                         check=True, timeout=120, capture_output=True, text=True)
    console = [line.split("] ", 1)[-1] for line in run.stderr.splitlines() if ":CONSOLE" in line]
    return run.stdout, console

"""Command ``ofrf compile``: the solvers' kernels compiled ahead of their first use."""

from __future__ import annotations

import time
from typing import Annotated, Optional

import typer

__all__ = ["PANEL", "compile_kernels", "register"]

PANEL = "Set-up"


def register(app: typer.Typer) -> None:
    """Add ``compile`` to ``app``.

    Parameters
    ----------
    app
        The ``ofrf`` application.
    """
    app.command("compile", rich_help_panel=PANEL)(compile_kernels)


def compile_kernels(
    processes: Annotated[Optional[int], typer.Option("--processes", min=1,
                                                     help="Worker processes (default: the CPU count).")] = None,
) -> None:
    """Compile the solvers' kernels ahead of their first use, the independent groups in parallel processes.

    The compiled code is cached on disk; later runs load it. Without this, the first solve in a fresh
    installation compiles its kernels on the spot (up to about a minute on 2 cores).
    """
    from ..solve.precompile import precompile
    from ..vehicle.ride import RIDE_COMPILE_SECONDS, compile_ride_kernel

    t0 = time.perf_counter()
    seconds = precompile(processes=processes, extra={"rides": (compile_ride_kernel, RIDE_COMPILE_SECONDS)})
    for group, t in seconds.items():
        typer.echo(f"{group}: {t:.1f} s")
    typer.echo(f"kernels ready in {time.perf_counter() - t0:.1f} s")
    raise typer.Exit(0)  # (nothing computed carries a status)

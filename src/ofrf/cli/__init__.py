"""Command-line interface ``ofrf`` (typer; thin over the library).

Exit codes, one rule for every command (:func:`ofrf.status.exit_code` of the
statuses of what the command computed):

- 0: every point (step, branch end, fit, check) converged;
- 1: the command ran but some point did not: ``unstable``, ``unchecked``,
  ``not-settled``, ``diverging``, ``not-periodic``, ``ill-conditioned`` or ``failed`` (its
  status says why); the results are still written;
- 2: bad input, refused before anything is computed (one line on stderr,
  no traceback).

A command that computes nothing that carries a status (``road show``,
``tyre show``, ``compile``) exits 0 on success and 2 on bad input.

The package assembles the application from one module per command group
(:mod:`~ofrf.cli.steady`, :mod:`~ofrf.cli.continuation`,
:mod:`~ofrf.cli.volterra`, :mod:`~ofrf.cli.design`, :mod:`~ofrf.cli.vehicle`,
:mod:`~ofrf.cli.study`, :mod:`~ofrf.cli.kernels`); the groups share
:mod:`~ofrf.cli.options` and :mod:`~ofrf.cli.runs` and never import this
package. Heavy modules are imported inside the commands so that
``ofrf --help`` starts fast.
"""

from __future__ import annotations

import sys
from typing import Annotated, Any

import typer
import typer.core

from .. import __version__
from . import continuation, design, kernels, steady, study, vehicle, volterra

__all__ = ["GROUPS", "PANELS", "app", "main"]

#: command groups of ``ofrf --help``, in this order
PANELS = ("Steady state", "Volterra series and OFRF", "Design and components", "Vehicles", "Studies and reports")

#: the modules that register the commands, in the order ``--help`` lists them within a panel
GROUPS = (steady, continuation, volterra, design, vehicle, study, kernels)


class _GroupedHelp(typer.core.TyperGroup):
    """Plain-text help with the commands listed by task (no rich rendering: ``--help`` stays fast)."""

    def format_commands(self, ctx: Any, formatter: Any) -> None:
        groups: dict[str, list[tuple[str, str]]] = {}
        for name in self.list_commands(ctx):
            cmd = self.get_command(ctx, name)
            if cmd is None or cmd.hidden:
                continue
            panel = getattr(cmd, "rich_help_panel", None) or "Other"
            groups.setdefault(panel, []).append((name, cmd.get_short_help_str(limit=formatter.width - 20)))
        for panel in [p for p in PANELS if p in groups] + [p for p in groups if p not in PANELS]:
            with formatter.section(panel):
                formatter.write_dl(groups[panel])


app = typer.Typer(
    cls=_GroupedHelp,
    name="ofrf",
    help=(
        "Nonlinear frequency-domain analysis and design of vehicle suspensions.\n\n"
        "Exit codes: 0 every point converged; 1 some point did not (unstable, unchecked, not-settled, "
        "diverging, not-periodic, ill-conditioned or failed; results are still written); 2 bad input."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"ofrf {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit.")
    ] = False,
) -> None:
    """Nonlinear frequency-domain analysis and design of vehicle suspensions."""


for _group in GROUPS:
    _group.register(app)
del _group


#: the commands that run the compiled solvers (they import numba anyway; the others are not slowed by it)
_SOLVING = frozenset({"response", "sweep", "continue", "fit-ofrf", "design", "run", "reproduce", "demo", "vehicle"})


def _compile_notice() -> Any:
    """A note on stderr when a command compiles the solvers' kernels (a first run after installing); none for
    the commands that do not solve (``ofrf compile`` reports its own progress)."""
    import contextlib

    if len(sys.argv) < 2 or sys.argv[1] not in _SOLVING or "--help" in sys.argv[2:]:
        return contextlib.nullcontext()
    from ..solve.precompile import first_compile_notice

    return first_compile_notice(lambda text: print(f"note: {text}", file=sys.stderr, flush=True))


def main() -> None:
    """Entry point of the ``ofrf`` script: run the command, exit with its code.

    Bad input (an :class:`~ofrf.errors.OfrfError` or a usage error of the command-line parser) prints one
    line, ``error: …``, on stderr and exits 2.
    """
    import warnings

    from ..errors import OfrfError, caused_by_interrupt

    try:
        with warnings.catch_warnings():
            # numeric warnings (an overflow in a point that then fails) are reported by each point's status
            # and message; on stderr they would only break the one-line error rule
            warnings.simplefilter("ignore", RuntimeWarning)
            with _compile_notice():
                rc = app(standalone_mode=False)
    except OfrfError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    except SystemExit:
        raise
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        sys.exit(130)
    except Exception as exc:
        if caused_by_interrupt(exc):  # Ctrl-C inside compiled code
            print("interrupted", file=sys.stderr)
            sys.exit(130)
        # usage errors of the command-line parser (click, vendored or not, depending on the typer version)
        fmt = getattr(exc, "format_message", None)
        code = getattr(exc, "exit_code", None)
        if callable(fmt) and isinstance(code, int):
            ctx = getattr(exc, "ctx", None)
            where = f"{ctx.command_path}: " if ctx is not None and getattr(ctx, "command_path", None) else ""
            msg = " ".join(str(fmt()).split())
            print(f"error: {where}{msg} (see --help)", file=sys.stderr)
            sys.exit(code)
        if type(exc).__name__ == "Abort":
            print("aborted", file=sys.stderr)
            sys.exit(1)
        raise
    sys.exit(rc if isinstance(rc, int) else 0)

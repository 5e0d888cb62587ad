"""Command-line interface ``ofrf`` (typer; thin over the library).

Exit codes (:func:`ofrf.status.exit_code`): 0 every point converged, 1 the
analysis ran but some point did not (its status says why), 2 bad input (one
line on stderr, no traceback).
Heavy modules are imported inside the commands so that ``ofrf --help`` starts
fast.
"""

from __future__ import annotations

import sys

from . import study as _study  # noqa: F401  (registers run)
from . import continuation as _continuation  # noqa: F401  (registers continue)
from . import vehicle as _vehicle  # noqa: F401  (registers road, tyre)
from . import volterra as _volterra  # noqa: F401  (registers the gfrf and ofrf commands)
from .app import app

__all__ = ["app", "main"]


def main() -> None:
    """Entry point of the ``ofrf`` script."""
    import warnings

    from ..errors import OfrfError

    try:
        with warnings.catch_warnings():
            # numeric warnings (an overflow in a point that then fails) are reported by each point's status
            # and message; on stderr they would only break the one-line error rule
            warnings.simplefilter("ignore", RuntimeWarning)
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

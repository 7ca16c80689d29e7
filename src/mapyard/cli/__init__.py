"""Command-line front end: ``mapyard`` (typer app in ``app``, command bodies per domain)."""

from __future__ import annotations

import os
import sys


def main() -> None:
    """Entry point: runs the app and turns mapyard's errors into a message and exit code 2.

    The process ends with ``os._exit`` after flushing its output: tearing down numba's compiled
    code at interpreter exit costs 0.3-0.6 s and nothing is left to clean up by then.
    """
    from mapyard.errors import MapyardError

    code: int | str | None = 0
    try:
        from mapyard.cli.app import app

        app()
    except SystemExit as exc:
        code = exc.code
    except MapyardError as exc:
        from rich.console import Console

        Console(stderr=True).print(f"[bold red]error:[/] {exc}", highlight=False)
        code = 2
    sys.stdout.flush()
    sys.stderr.flush()
    if isinstance(code, str):
        print(code, file=sys.stderr)  # noqa: T201
        code = 1
    os._exit(code or 0)

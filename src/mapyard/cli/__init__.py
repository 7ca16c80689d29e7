"""Command-line front end: ``mapyard`` (typer app in ``app``, command bodies per domain)."""

from __future__ import annotations

import sys


def main() -> None:
    """Entry point: runs the app and turns mapyard's errors into a message and exit code 2."""
    from mapyard.errors import MapyardError

    try:
        from mapyard.cli.app import app

        app()
    except MapyardError as exc:
        from rich.console import Console

        Console(stderr=True).print(f"[bold red]error:[/] {exc}", highlight=False)
        sys.exit(2)

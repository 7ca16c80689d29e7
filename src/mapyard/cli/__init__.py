"""Command-line front end."""


def main() -> None:
    from mapyard.cli.app import app

    app()

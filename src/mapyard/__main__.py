"""``python -m mapyard``: the command-line interface."""

from mapyard.cli import main

main()

"""``python -m ofrf`` runs the command-line interface."""

from .cli import main

main()

"""``python -m smarthand`` runs the command-line interface."""

from smarthand.cli.main import program

program()

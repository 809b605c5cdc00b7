"""Command-line interface (``smarthand``)."""

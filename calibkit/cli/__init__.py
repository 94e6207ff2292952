"""Command-line interface (``calibkit``). See :mod:`calibkit.cli.main`."""

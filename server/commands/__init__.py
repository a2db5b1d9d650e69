"""Subcommands of the ``icpl`` command line (see ``server/cli.py``)."""

"""The option every writing command shares for the output guard (not a command module: it registers nothing).

It belongs with the shared options in ``tage_data/cli/options.py``; it is here until that file's owner moves it.
"""

from __future__ import annotations

import typer


def allow_empty_option() -> typer.models.OptionInfo:
    """``--allow-empty``: replace an earlier output that holds instructions with one that holds none."""
    return typer.Option("--allow-empty", help="Replace an earlier output that holds instructions even when the new "
                                              "one holds none (refused otherwise; see docs/safe-io.md).")

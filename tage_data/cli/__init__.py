"""The ``tage`` command line. Every module in ``tage_data/cli/commands`` registers its commands on import;
each command only parses options and calls one plain library function."""

from __future__ import annotations

import importlib
import pkgutil

from ..errors import TageError
from . import commands, msg
from .app import app


def _load_commands() -> None:
    for mod in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        importlib.import_module(f"{commands.__name__}.{mod.name}")


def main() -> None:
    _load_commands()
    try:
        app()
    except TageError as e:
        msg.fail(e.message, where=e.where, fix=e.fix)
    except KeyboardInterrupt:
        msg.fail("interrupted", exit_code=130)
    except BrokenPipeError:
        pass


__all__ = ["app", "main"]

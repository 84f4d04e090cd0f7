"""The ``tage`` command line. Every command module registers its commands on import; the modules are listed
as ``tage.commands`` entry points (pyproject.toml), so other packages add commands without this package
knowing them. Each command only parses options and calls one plain library function."""

from __future__ import annotations

from ..errors import TageError
from . import msg
from .app import app


def main() -> None:
    try:
        from ..plugins import load_commands

        for name, why in load_commands().items():
            msg.warn(f"the command module {name!r} could not be loaded ({why}); reinstall tagE")
        app()
    except TageError as e:
        msg.fail(e.message, where=e.where, fix=e.fix)
    except KeyboardInterrupt:
        msg.fail("interrupted", exit_code=130)
    except BrokenPipeError:
        pass


__all__ = ["app", "main"]

"""What other packages contribute to tagE, through Python entry points (the standard registry):

* ``tage.commands``: modules that attach commands to the ``tage`` app when imported (``tage_data`` registers
  its own the same way, so ``tage --help`` lists exactly what is registered). A command module imports only
  typer and tagE at the top; heavy dependencies are imported inside the command, after :func:`extras.require`.
* ``tage.predictors``: ``predict(model_dir, instructions, **options) -> (predictions, info)``, used by
  ``tage evaluate --model`` so that the scorer needs no model package.

``tage_data`` itself imports nothing from the packages above it.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib.metadata import EntryPoint, entry_points

from .errors import TageError
from .extras import MissingExtraError

COMMANDS = "tage.commands"
PREDICTORS = "tage.predictors"


def _group(group: str) -> list[EntryPoint]:
    return sorted(entry_points(group=group), key=lambda ep: ep.name)


def load_commands() -> dict[str, str]:
    """Import every registered command module. Returns the ones that could not be imported, with the reason:
    one broken plug-in must not take the whole command line down with it."""
    eps = _group(COMMANDS)
    if not eps:
        raise TageError("no tage commands are registered (the package metadata is missing)",
                        fix="install tagE with pip (pip install -e . in a checkout)")
    broken = {}
    for ep in eps:
        try:
            ep.load()
        except Exception as e:  # noqa: BLE001 - reported to the user by the CLI, with the entry point's name
            broken[ep.name] = f"{ep.value}: {type(e).__name__}: {e}"
    return broken


def predictor(name: str = "tage-model") -> Callable:
    """The registered predictor ``name``; a missing model package is a :class:`MissingExtraError`."""
    for ep in _group(PREDICTORS):
        if ep.name == name:
            try:
                return ep.load()
            except MissingExtraError:
                raise
            except ImportError as e:
                raise MissingExtraError("model", (e.name or "torch").split(".")[0], "running a model") from None
    known = ", ".join(ep.name for ep in _group(PREDICTORS)) or "none"
    raise TageError(f"no predictor named {name!r} is registered (registered: {known})",
                    fix="pip install 'tage[model]'")

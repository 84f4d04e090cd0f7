"""Optional dependencies. A command that needs an extra calls :func:`require` before it imports the extra's
modules; a missing one becomes one clear message naming the extra and the pip command (exit 2 in the CLI),
never a ``ModuleNotFoundError`` traceback."""

from __future__ import annotations

import importlib
from types import ModuleType

from .errors import TageError

#: extra name -> the top-level modules it brings (pyproject.toml's [project.optional-dependencies])
EXTRAS: dict[str, tuple[str, ...]] = {
    "nlp": ("spacy",),
    "annotator": ("textual",),
    "model": ("torch", "transformers", "safetensors"),
    "plot": ("matplotlib",),
    "hf": ("datasets",),
    "hub": ("pyarrow",),
}


class MissingExtraError(TageError):
    """An optional dependency is not installed."""

    def __init__(self, extra: str, module: str, what: str | None = None):
        needs = f"{what} needs" if what else "this needs"
        super().__init__(f"{needs} the `{extra}` extra ({module} is not installed)",
                         fix=f"pip install 'tage[{extra}]'")
        self.extra = extra
        self.module = module


def require(extra: str, what: str | None = None) -> None:
    """Import every module of ``extra`` or raise :class:`MissingExtraError`; ``what`` names the feature."""
    for module in EXTRAS[extra]:
        import_module(module, extra, what)


def import_module(module: str, extra: str, what: str | None = None) -> ModuleType:
    """``importlib.import_module`` that names the extra to install when ``module`` (or a dependency of its
    own that is missing) cannot be imported."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        missing = (e.name or module).split(".")[0]
        if missing != module.split(".")[0] and not _is_extra_module(missing):
            raise  # a broken installation of something else: not ours to rename
        raise MissingExtraError(extra, missing, what) from None


def _is_extra_module(name: str) -> bool:
    return any(name in mods for mods in EXTRAS.values())

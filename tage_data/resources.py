"""Where the data files that ship with tagE live: inventories, vocabularies, mappings and JSON Schemas
(``schemas/`` in the repository) and corpus recipes (``corpora/recipes/``).

Both folders are packaged as ``tage_data._schemas`` and ``tage_data._recipes`` (see pyproject.toml), so
``importlib.resources`` finds them in a wheel and in an editable checkout alike. ``$TAGE_SCHEMAS`` and
``$TAGE_RECIPES`` point elsewhere, e.g. at a folder with an extra vocabulary.
"""

from __future__ import annotations

import os
from importlib.resources import files
from pathlib import Path


def _package_folder(package: str) -> Path:
    return Path(str(files(package)))


def schemas_dir() -> Path:
    env = os.environ.get("TAGE_SCHEMAS")
    return Path(env) if env else _package_folder("tage_data._schemas")


def recipes_dir() -> Path:
    env = os.environ.get("TAGE_RECIPES")
    return Path(env) if env else _package_folder("tage_data._recipes")

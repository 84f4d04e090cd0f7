"""The one rule for names that become file names: split names (``<split>.jsonl``, ``<split>.csv``, …) and the
files a manifest lists.

Such a name comes from data a user or a third party wrote, and it is joined to an output or input folder, so it
must never be able to leave that folder or name something special. A safe name is a plain name:

* letters, digits, ``_``, ``-`` and ``.``, starting with a letter or a digit (so no ``/``, ``\\``, NUL, no
  absolute path, no ``.``, ``..`` or hidden file, no leading ``-`` that a shell would read as an option);
* no ``..`` anywhere and no trailing ``.`` (Windows drops it, so ``train.`` would be ``train``);
* not a Windows device name (``CON``, ``NUL``, ``COM1``, …, with or without an extension);
* at most :data:`MAX_NAME_LENGTH` characters (a file system allows 255 bytes, and a suffix is added).

:func:`name_problem` says why a name breaks the rule; :func:`check_file_name` raises a clear
:class:`~tage_data.errors.InputError`; :data:`SafeName` is the pydantic field type that
apply the rule in the data model and in the manifest.
"""

from __future__ import annotations

import re
from functools import lru_cache
from typing import Annotated

from pydantic import AfterValidator, Field

from .errors import InputError

NAME_PATTERN = r"[A-Za-z0-9][A-Za-z0-9_.-]*"
MAX_NAME_LENGTH = 100
RULE = "letters, digits, '_', '-' and '.', starting with a letter or a digit, e.g. train, dev, test"

_NAME = re.compile(NAME_PATTERN)
_WINDOWS_DEVICES = frozenset({"CON", "PRN", "AUX", "NUL", *(f"COM{i}" for i in range(1, 10)),
                              *(f"LPT{i}" for i in range(1, 10))})


def name_problem(name: object) -> str | None:
    """Why ``name`` cannot be a plain file name, or None when it can."""
    if not isinstance(name, str):
        return f"it is a {type(name).__name__}, not a string"
    return _str_problem(name)


@lru_cache(maxsize=256)  # a corpus has a handful of split names, each checked on every record
def _str_problem(name: str) -> str | None:
    if not name:
        return "it is empty"
    if len(name) > MAX_NAME_LENGTH:
        return f"it is {len(name)} characters long (at most {MAX_NAME_LENGTH})"
    if not _NAME.fullmatch(name):
        return _first_bad_character(name)
    if ".." in name:
        return "it contains '..'"
    if name.endswith("."):
        return "it ends with '.'"
    if name.split(".", 1)[0].upper() in _WINDOWS_DEVICES:
        return "it is a reserved device name on Windows"
    return None


def _first_bad_character(name: str) -> str:
    if name.startswith(("/", "\\")) or re.match(r"[A-Za-z]:[/\\]", name):
        return "it is an absolute path"
    if "/" in name or "\\" in name:
        return "it contains a path separator"
    if "\0" in name:
        return "it contains a NUL character"
    if not _NAME.match(name):
        return f"it starts with {name[0]!r}"
    bad = next(c for c in name if not _NAME.fullmatch("a" + c))
    return f"it contains {bad!r}"


def is_safe_name(name: object) -> bool:
    return name_problem(name) is None


def check_file_name(name: object, what: str = "name", *, file: str | None = None, line: int | None = None) -> str:
    """``name`` itself when it is a safe plain file name; else a clear :class:`InputError` saying ``what`` it is
    (``"split name"``, ``"manifest entry"``), why it is refused and how to fix it."""
    problem = name_problem(name)
    if problem is not None:
        raise InputError(f"{what} {name!r} cannot be a file name: {problem}", file=file, line=line,
                         fix=f"use {RULE}")
    return name  # type: ignore[return-value]


def _validated(name: str) -> str:
    problem = name_problem(name)
    if problem is not None:
        raise ValueError(f"{name!r} cannot be a file name: {problem}; use {RULE}")
    return name


_SCHEMA = {"pattern": f"^{NAME_PATTERN}$", "maxLength": MAX_NAME_LENGTH}

SafeName = Annotated[str, AfterValidator(_validated), Field(json_schema_extra=_SCHEMA)]
"""A pydantic field type for a name that becomes a file name: a split name (the data model refuses an unsafe one)
or a file of a corpus folder as a manifest lists it."""

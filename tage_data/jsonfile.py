"""Reading JSON a user or the package gave us: one place that turns every way it can fail into an
:class:`~tage_data.errors.InputError` with the file, the line and a fix.

Two rules hold for every JSON file tagE reads: a key may occur only once in an object (Python's ``json`` and
pydantic keep the last value silently, so ``{"split": "train", "split": "test"}`` would be a test record that
looks like a train record to a person), and a UTF-8 byte-order mark at the start is ignored (RFC 8259 allows
that; the validator reports it as TG706).
"""

from __future__ import annotations

import codecs
import json
from pathlib import Path
from typing import Any

from .errors import InputError

BOM = codecs.BOM_UTF8


class DuplicateKeyError(ValueError):
    def __init__(self, key: str):
        super().__init__(f"key {key!r} occurs twice in one object")
        self.key = key


def _unique_pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    obj = dict(pairs)
    if len(obj) != len(pairs):
        seen: set[str] = set()
        for key, _ in pairs:
            if key in seen:
                raise DuplicateKeyError(key)
            seen.add(key)
    return obj


def loads_unique(text: str | bytes) -> Any:
    """``json.loads`` that raises :class:`DuplicateKeyError` (a ``ValueError``) for a key repeated in an object."""
    return json.loads(text, object_pairs_hook=_unique_pairs)


def duplicate_key(text: str | bytes) -> str | None:
    """The first key that occurs twice in one object of the JSON document ``text``, or None (also None when
    ``text`` is not JSON at all: reporting that is the parser's job)."""
    try:
        loads_unique(text)
    except DuplicateKeyError as e:
        return e.key
    except (ValueError, RecursionError):
        return None
    return None


def reject_duplicate_keys(text: str | bytes, *, file: str | Path | None = None, line: int | None = None) -> None:
    """Raise a clear :class:`InputError` when a key occurs twice in one object of ``text`` (one JSON Lines
    record, say), naming the key, the file and the line."""
    key = duplicate_key(text)
    if key is not None:
        raise InputError(f"key {key!r} occurs twice in one JSON object", file=None if file is None else str(file),
                         line=line, fix=f"keep one {key!r}: readers would silently take the last value")


def key_occurrences(text: str | bytes) -> int | None:
    """At least the number of keys in the compact JSON ``text`` (every ``":``; a string holding ``":`` counts
    too), or None when ``text`` has whitespace before a colon, where a key could hide from the count."""
    if isinstance(text, str):
        return None if " :" in text or "\t:" in text or "\r:" in text else text.count('":')
    return None if b" :" in text or b"\t:" in text or b"\r:" in text else text.count(b'":')


def strip_bom(data: bytes) -> bytes:
    """``data`` without a leading UTF-8 byte-order mark."""
    return data[len(BOM):] if data.startswith(BOM) else data


def load_json(path: Path | str, *, what: str = "file", fix: str | None = None) -> Any:
    """The parsed content of ``path``. ``what`` names it in messages ("inventory file", "mapping file");
    ``fix`` is offered when the file is missing."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{what} not found", file=str(path), fix=fix) from None
    except OSError as e:
        raise InputError(f"cannot read the {what}: {e.strerror or e}", file=str(path)) from None
    try:
        text = strip_bom(data).decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        raise InputError(f"{what} is not UTF-8 (byte 0x{data[e.start]:02x} at offset {e.start})", file=str(path),
                         line=line, fix="save the file as UTF-8") from None
    try:
        return loads_unique(text)
    except DuplicateKeyError as e:
        raise InputError(f"invalid JSON: {e}", file=str(path), line=line_of(text, e.key, 2),
                         fix=f"keep one {e.key!r}") from None
    except json.JSONDecodeError as e:
        raise InputError(f"invalid JSON: {e.msg} (column {e.colno})", file=str(path), line=e.lineno) from None
    except RecursionError:
        raise InputError("invalid JSON: nested too deeply", file=str(path)) from None


def line_of(text: str, value: str, nth: int = 1) -> int | None:
    """The 1-based line where the JSON string ``value`` occurs for the ``nth`` time in ``text``, or None: where a
    message about one entry (or one repeated key) of a JSON file points."""
    needle, at = json.dumps(value, ensure_ascii=False), -1
    for _ in range(nth):
        at = text.find(needle, at + 1)
        if at < 0:
            return None
    return text.count("\n", 0, at) + 1

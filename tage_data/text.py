"""Small text helpers that several modules share, defined once."""

from __future__ import annotations

from collections.abc import Iterable


def comma_list(values: str | Iterable[str] | None) -> tuple[str, ...]:
    """The items of a comma-separated option, also repeated: ``"a,b"`` or ``["a,b", "c"]`` -> ``("a", "b", "c")``.
    Blank items are dropped; order is kept and repeats are removed."""
    if values is None:
        return ()
    if isinstance(values, str):
        values = (values,)
    return tuple(dict.fromkeys(v.strip() for value in values for v in value.split(",") if v.strip()))

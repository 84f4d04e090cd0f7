"""Small text helpers that several modules share, defined once."""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Iterable

from .errors import TageError

# Apostrophes join the parts of one word ("don't", "robot's"); every other non-word character separates words.
_APOSTROPHES = re.compile("['\u2018\u2019\u02bc\u0060\u00b4]")
_ASCII_SEPARATORS = re.compile(r"[\W_]+", re.ASCII)


def identity_key(text: str) -> str:
    """What "identical text" means for the duplicate and leakage checks (``tage validate``'s TG801-TG803) and
    for ``tage split``'s text groups and word overlap: two instructions are the same input when their keys are
    equal.

    The rule, in order:

    1. Unicode NFKC (full-width letters, ligatures and the like fold to their plain forms), then case folding;
    2. apostrophes are deleted, so a contraction stays one word: ``"Don't"`` -> ``"dont"``;
    3. every other character that is not a letter, a digit or a combining mark — punctuation, hyphens, dashes,
       underscores, symbols — becomes a space: ``"pick-up"`` is ``"pick up"``, ``"cup."`` is ``"cup"``;
    4. runs of whitespace become one space, with none at either end.

    So ``"Pick-up the cup."``, ``"pick up  the cup"`` and ``"PICK UP THE CUP!"`` are one text; ``"pickup the cup"``
    is another (a hyphen separates words, it does not join them). The key's words (``identity_key(t).split()``)
    are the words the splitter's overlap measures count.
    """
    folded = _APOSTROPHES.sub("", unicodedata.normalize("NFKC", text).casefold())
    if folded.isascii():  # the usual case, on the fast path
        return " ".join(_ASCII_SEPARATORS.sub(" ", folded).split())
    # letters (L), combining marks (M: Devanagari vowel signs, …) and digits (N) are word characters
    return " ".join("".join(c if unicodedata.category(c)[0] in "LMN" else " " for c in folded).split())


def comma_list(values: str | Iterable[str] | None) -> tuple[str, ...]:
    """The items of a comma-separated option, also repeated: ``"a,b"`` or ``["a,b", "c"]`` -> ``("a", "b", "c")``.
    Blank items are dropped; order is kept and repeats are removed."""
    if values is None:
        return ()
    if isinstance(values, str):
        values = (values,)
    return tuple(dict.fromkeys(v.strip() for value in values for v in value.split(",") if v.strip()))


def strict_comma_list(value: str, option: str) -> tuple[str, ...]:
    """The items of a comma-separated option where position matters (``--ratios 0.6,0.1,0.3``): every item is
    kept, in order, repeats included, and a blank item is an error naming its position (``0.6,,0.4``), because
    dropping it would silently shift the values that follow onto other names."""
    items = tuple(v.strip() for v in value.split(","))
    for i, item in enumerate(items, 1):
        if not item:
            raise TageError(f"{option} {value!r}: item {i} of {len(items)} is empty",
                            fix=f"remove the stray comma, e.g. {option} {','.join(v for v in items if v) or '…'}")
    return items

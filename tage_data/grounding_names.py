"""Grounding chunks whose words contradict their class (``tage validate --grounding-names``, TG407-TG409).

A BIO chunk says "these words are a thing of class c". When the words name no name of c
(tage_data/class_names.py) the chunk may still be right: "me" is a person and a "safe" a drawer in the
tagE release, and no table of names lists every such word. These checks flag only the chunks where the
words point elsewhere, each a known way for a layer to go wrong:

* TG409, the name is beside the chunk: the word just before or after it, ungrounded, names c ("a [wooden]
  table" grounded `table`). The chunk sits on a modifier and the thing is next to it;
* TG407, the words end in a name of another class and name no name of c ("the [blue block]" grounded
  `person`): a label slipped;
* TG408, a word is spelt almost like a one-word name of c (one letter inserted, dropped or changed) and is
  not it ("[closest]" grounded `closet`): a string match that went wrong. A word that only adds to a name's
  front or back ("iphone", "bookcase") is a compound, not a slip, and is left alone.

They are warnings and opt-in (like TG205): conventions differ between corpora, and a warning asks for a
look, not a change. The counts on the tagE release are in benchmarks/RESULTS.md.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from .class_names import NameTable, singulars
from .findings import Finding
from .grounding import Chunk, chunks
from .model import Instruction
from .regrounding import normalise_word

MIN_SPELLING_LENGTH = 5  # shorter words are too often another word one letter away ("cup", "cap")


def grounding_name_findings(ins: Instruction, table_of: Callable[[str], NameTable | None]) -> list[Finding]:
    """TG407-TG409 for every chunk of every grounding layer of ``ins``; ``table_of(vocabulary key)`` gives the
    vocabulary's names (None: a vocabulary this installation does not know, which TG405 reports)."""
    out: list[Finding] = []
    for layer in ins.grounding:
        table = table_of(layer.vocabulary)
        if table is None or len(layer.tags) != len(ins.tokens):
            continue
        for chunk in chunks(layer.tags):
            f = _chunk_finding(ins.tokens, layer.tags, chunk, table)
            if f is not None:
                f.message = f"{layer.vocabulary}, tokens {chunk.start}..{chunk.end}: {f.message}"
                out.append(f)
    return out


def _chunk_finding(tokens: Sequence[str], tags: Sequence[str], chunk: Chunk, table: NameTable) -> Finding | None:
    c = chunk.label
    words = tokens[chunk.start: chunk.end + 1]
    found = table.find(words, plurals=True)
    if any(c in classes for _, _, classes in found):
        return None
    # The head of an English noun phrase comes last: only a name that ends the chunk says what it is
    # ("bathroom lights" are lights, and naming the bathroom is no contradiction).
    named = set(found[-1][2]) if found and found[-1][1] == len(words) - 1 else set()
    phrase = " ".join(words)
    for side, (i, j) in (("after", _name_after(tokens, tags, chunk.end, c, table)),
                         ("before", _name_before(tokens, tags, chunk.start, c, table))):
        if i is not None:
            return Finding("", 0, "TG409", f"{c} is grounded on {phrase!r}, and the ungrounded "
                           f"{' '.join(tokens[i: j + 1])!r} just {side} it names {c}", text=phrase,
                           fix="move the chunk onto the name, or widen it to cover both")
    if named:
        return Finding("", 0, "TG407", f"{phrase!r} is grounded {c} but names {', '.join(sorted(named))}",
                       text=phrase, fix=f"check the label: the words name {' or '.join(sorted(named))}")
    near = _spelt_like(words, c, table)
    if near is not None:
        word, name = near
        return Finding("", 0, "TG408", f"{phrase!r} is grounded {c}: {word!r} is spelt almost like the name "
                       f"{name!r} and is not it", text=phrase,
                       fix=f"a string match gone wrong? ground the word that names {c}, or nothing")
    return None


def _name_after(tokens, tags, end: int, c: str, table: NameTable) -> tuple[int | None, int | None]:
    for start, stop, classes in table.find(tokens[end + 1:], plurals=True)[:1]:
        i, j = end + 1 + start, end + 1 + stop
        if start == 0 and c in classes and all(t == "O" for t in tags[i: j + 1]):
            return i, j
    return None, None


def _name_before(tokens, tags, start: int, c: str, table: NameTable) -> tuple[int | None, int | None]:
    for first, last, classes in table.find(tokens[:start], plurals=True)[-1:]:
        if last == start - 1 and c in classes and all(t == "O" for t in tags[first: last + 1]):
            return first, last
    return None, None


def _spelt_like(words: Sequence[str], c: str, table: NameTable) -> tuple[str, str] | None:
    names = [p[0] for p, classes in table.phrases.items() if len(p) == 1 and c in classes
             and len(p[0]) >= MIN_SPELLING_LENGTH]
    for w in (normalise_word(t) for t in words):
        if len(w) < MIN_SPELLING_LENGTH or w in names or any(s in names for s in singulars(w)):
            continue
        for name in names:
            if not (w.startswith(name) or w.endswith(name)) and edit_distance(w, name, limit=1) <= 1:
                return w, name
    return None


def edit_distance(a: str, b: str, limit: int) -> int:
    """Levenshtein distance of ``a`` and ``b`` when it is at most ``limit``, else ``limit + 1`` (found as soon as
    a whole row of the table exceeds it)."""
    if abs(len(a) - len(b)) > limit:
        return limit + 1
    prev = list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        cur = [i]
        for j, cb in enumerate(b, 1):
            cur.append(min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (ca != cb)))
        if min(cur) > limit:
            return limit + 1
        prev = cur
    return min(prev[-1], limit + 1)

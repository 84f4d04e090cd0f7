"""The seq2seq target string of the tagE release (column ``seq2seq_output``).

Grammar (lowercased; whitespace around separators is free, canonical spacing as written below)::

    structure := task ( " ; " task )*
    task      := TYPE " : " PHRASE ( " , " argument )*
    argument  := TYPE " : " PHRASE " :" GROUNDING

Phrases are the span's tokens joined by one space. A phrase token may not be one of the separators
(``;``, ``,``) nor contain ``:``; the writer refuses such phrases rather than write something unreadable.
Modifiers are not part of this notation.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ..errors import ParseError

_SEP = re.compile(r"\s*([;,])\s*")


@dataclass(frozen=True)
class Seq2SeqArgument:
    type: str
    phrase: str
    grounding: str


@dataclass(frozen=True)
class Seq2SeqTask:
    type: str
    phrase: str
    arguments: tuple[Seq2SeqArgument, ...] = ()


def _pieces(text: str) -> list[tuple[str, str, int]]:
    """Split at ``;`` and ``,`` into (separator-before, piece, offset)."""
    out, last, sep = [], 0, ""
    for m in _SEP.finditer(text):
        out.append((sep, text[last : m.start()], last))
        sep, last = m.group(1), m.end()
    out.append((sep, text[last:], last))
    return out


def _type_and_phrase(piece: str, offset: int, text: str, what: str) -> tuple[str, str, int]:
    colon = piece.find(":")
    if colon < 0:
        raise ParseError(f"{what} has no ' : ' between its type and phrase", text, offset)
    type_ = piece[:colon].strip()
    if not re.fullmatch(r"[a-z_][a-z0-9_]*", type_):
        raise ParseError(f"{what} type {type_!r} is not a lowercase type name", text, offset)
    return type_, piece[colon + 1 :], offset + colon + 1


def parse_seq2seq(text: str) -> tuple[Seq2SeqTask, ...]:
    """Read a seq2seq string; raises :class:`ParseError` with the failing position."""
    if not text.strip():
        raise ParseError("empty seq2seq string", text, 0)
    tasks: list[Seq2SeqTask] = []
    for sep, piece, off in _pieces(text):
        if not piece.strip():
            raise ParseError(f"empty element after {sep!r}" if sep else "empty element", text, off)
        if sep in ("", ";"):
            type_, phrase, poff = _type_and_phrase(piece, off, text, "task")
            phrase = " ".join(phrase.split())
            if ":" in phrase:
                raise ParseError("a task carries no grounding: unexpected ':'", text, poff + phrase.find(":"))
            if not phrase:
                raise ParseError("task has an empty phrase", text, poff)
            tasks.append(Seq2SeqTask(type_, phrase))
            continue
        type_, rest, poff = _type_and_phrase(piece, off, text, "argument")
        colon = rest.rfind(":")
        if colon < 0:
            raise ParseError("argument has no ':grounding' after its phrase", text, poff + len(rest.rstrip()))
        phrase, grounding = " ".join(rest[:colon].split()), rest[colon + 1 :].strip()
        if not phrase:
            raise ParseError("argument has an empty phrase", text, poff)
        if ":" in phrase:
            raise ParseError("unexpected ':' inside an argument phrase", text, poff + rest.find(":"))
        if not re.fullmatch(r"\S+", grounding):
            raise ParseError("grounding label must be one word, e.g. ':cup' or ':unk'", text, poff + colon)
        prev = tasks[-1]
        tasks[-1] = Seq2SeqTask(prev.type, prev.phrase, (*prev.arguments, Seq2SeqArgument(type_, phrase, grounding)))
    return tuple(tasks)


def _check_phrase(phrase: str) -> str:
    tokens = phrase.split()
    if not tokens or any(t in (";", ",") or ":" in t for t in tokens):
        raise ValueError(f"phrase {phrase!r} cannot be written in a seq2seq string (empty, or holds ';', ',' or ':')")
    return " ".join(tokens)


def write_seq2seq(tasks: tuple[Seq2SeqTask, ...] | list[Seq2SeqTask]) -> str:
    """The one canonical written form."""
    out = []
    for t in tasks:
        parts = [f"{t.type} : {_check_phrase(t.phrase)}"]
        parts += [f"{a.type} : {_check_phrase(a.phrase)} :{a.grounding}" for a in t.arguments]
        out.append(" , ".join(parts))
    return " ; ".join(out)

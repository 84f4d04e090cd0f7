"""The seq2seq target string of the tagE release (column ``seq2seq_output``).

Grammar (lowercased; whitespace around separators is free, canonical spacing as written below)::

    structure := task ( " ; " task )*
    task      := TYPE " : " PHRASE ( " , " argument )*
    argument  := TYPE " : " PHRASE " :" GROUNDING

Phrases are the span's tokens joined by one space. A phrase token may not be one of the separators
(``;``, ``,``) nor contain ``:``; the writer refuses such phrases rather than write something unreadable.
Modifiers are not part of this notation.

:func:`scan_seq2seq` reads tolerantly (a model's output, say): it keeps every task and argument it can read
and reports each defect with its position and whether anything was lost; :func:`parse_seq2seq` is the
strict reader built on it, as :mod:`.spanstring` has ``scan_span_string`` and ``parse_span_string``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ..errors import ParseError

_SEP = re.compile(r"\s*([;,])\s*")
_TYPE = re.compile(r"[a-z_][a-z0-9_]*")
_LABEL = re.compile(r"\S+")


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


@dataclass(frozen=True)
class Seq2SeqIssue:
    """A defect in a seq2seq string. ``repairable``: read anyway (an empty piece is skipped, a mis-cased type
    lowercased); otherwise the task or argument it is in was not read."""

    position: int
    message: str
    repairable: bool = False


@dataclass(frozen=True)
class Seq2SeqScan:
    text: str
    tasks: tuple[Seq2SeqTask, ...]
    issues: tuple[Seq2SeqIssue, ...]

    @property
    def unreadable(self) -> int:
        """Tasks and arguments that were written but could not be read (a scorer counts them as predictions)."""
        return sum(not i.repairable for i in self.issues)


def _pieces(text: str) -> list[tuple[str, str, int]]:
    """Split at ``;`` and ``,`` into (separator-before, piece, offset)."""
    out, last, sep = [], 0, ""
    for m in _SEP.finditer(text):
        out.append((sep, text[last : m.start()], last))
        sep, last = m.group(1), m.end()
    out.append((sep, text[last:], last))
    return out


class _Unreadable(Exception):
    def __init__(self, message: str, position: int):
        self.message, self.position = message, position


def _type_and_rest(piece: str, offset: int, what: str, issues: list[Seq2SeqIssue]) -> tuple[str, str, int]:
    """(type, text after its ':', offset of that text); a mis-cased type is lowercased and reported."""
    colon = piece.find(":")
    if colon < 0:
        raise _Unreadable(f"{what} has no ' : ' between its type and phrase", offset)
    type_ = piece[:colon].strip()
    if not _TYPE.fullmatch(type_):
        if not _TYPE.fullmatch(type_.lower()):
            raise _Unreadable(f"{what} type {type_!r} is not a lowercase type name", offset)
        issues.append(Seq2SeqIssue(offset, f"{what} type {type_!r} is not a lowercase type name", repairable=True))
        type_ = type_.lower()
    return type_, piece[colon + 1 :], offset + colon + 1


def _phrase(raw: str, offset: int, what: str) -> str:
    phrase = " ".join(raw.split())
    if not phrase:
        raise _Unreadable(f"{what} has an empty phrase", offset)
    return phrase


def _task(piece: str, offset: int, issues: list[Seq2SeqIssue]) -> Seq2SeqTask:
    type_, raw, poff = _type_and_rest(piece, offset, "task", issues)
    if ":" in raw:
        raise _Unreadable("a task carries no grounding: unexpected ':'", poff + raw.find(":"))
    return Seq2SeqTask(type_, _phrase(raw, poff, "task"))


def _argument(piece: str, offset: int, issues: list[Seq2SeqIssue]) -> Seq2SeqArgument:
    type_, rest, poff = _type_and_rest(piece, offset, "argument", issues)
    colon = rest.rfind(":")
    if colon < 0:
        raise _Unreadable("argument has no ':grounding' after its phrase", poff + len(rest.rstrip()))
    raw, grounding = rest[:colon], rest[colon + 1 :].strip()
    phrase = _phrase(raw, poff, "argument")
    if ":" in raw:
        raise _Unreadable("unexpected ':' inside an argument phrase", poff + raw.find(":"))
    if not _LABEL.fullmatch(grounding):
        raise _Unreadable("grounding label must be one word, e.g. ':cup' or ':unk'", poff + colon)
    return Seq2SeqArgument(type_, phrase, grounding)


def scan_seq2seq(text: str) -> Seq2SeqScan:
    """Read ``text`` tolerantly; never raises. Every defect is an issue; an unreadable task head makes its
    arguments unreadable too (they belong to no task that could be read)."""
    issues: list[Seq2SeqIssue] = []
    tasks: list[Seq2SeqTask] = []
    if not text.strip():
        return Seq2SeqScan(text, (), (Seq2SeqIssue(0, "empty seq2seq string", repairable=True),))
    args: list[Seq2SeqArgument] | None = None  # of the task being read; None: no readable task to attach to
    for sep, piece, off in _pieces(text):
        if not piece.strip():
            issues.append(Seq2SeqIssue(off, f"empty element after {sep!r}" if sep else "empty element", repairable=True))
            if sep != ",":
                args = None  # a task's place is empty: arguments after it have no task
            continue
        found: list[Seq2SeqIssue] = []
        try:
            if sep in ("", ";"):
                args = None
                task = _task(piece, off, found)
                tasks.append(task)
                args = []
            elif args is None:
                raise _Unreadable("argument outside a readable task", off)
            else:
                args.append(_argument(piece, off, found))
                tasks[-1] = Seq2SeqTask(tasks[-1].type, tasks[-1].phrase, tuple(args))
        except _Unreadable as e:
            found = [Seq2SeqIssue(e.position, e.message)]  # a casing note on an unread piece says nothing
        issues += found
    return Seq2SeqScan(text, tuple(tasks), tuple(issues))


def parse_seq2seq(text: str) -> tuple[Seq2SeqTask, ...]:
    """Strict reader: whitespace around separators is free, any other defect raises :class:`ParseError` at
    its position."""
    scan = scan_seq2seq(text)
    if scan.issues:
        first = scan.issues[0]
        raise ParseError(first.message, text, first.position)
    return scan.tasks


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

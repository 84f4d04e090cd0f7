"""The span-substructure string of the tagE release (column ``tage_output``).

Grammar (whitespace between lexemes is free; the canonical form is what :func:`write_span_string` writes)::

    structure    := substructure ( "|" substructure )*
    substructure := element ( ";" element )*        -- the first element is the task
    element      := INT INT TYPE modifier*
    modifier     := "-" INT INT TYPE                 -- canonical: no space after the dash

Canonical form: ``0 0 Placing; 2 2 Theme; 7 7 Goal -4 4 Relation | 9 9 Motion; 11 11 Goal``.

:func:`scan_span_string` reads tolerantly and reports every defect with its position, and says which
ones a repair can undo without guessing; :func:`parse_span_string` is the strict reader built on it.
"""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass, field

from ..errors import ParseError
from ..model import MAX_SPAN_INDEX, Argument, Modifier, Span, Task

# Span indices are ASCII digits only: ``\d`` (like ``int()`` and ``str.isdigit()``) also takes Arabic-Indic,
# Devanagari or full-width digits, which would be read as numbers with no finding.
_LEXEME = re.compile(r"(?P<ws>\s+)|(?P<int>[0-9]+)|(?P<sep>[|;])|(?P<dash>-)|(?P<word>[A-Za-z_][A-Za-z0-9_]*)")
_MAX_DIGITS = len(str(MAX_SPAN_INDEX))


@dataclass(frozen=True)
class SpanIssue:
    """A defect in a span string. ``repairable`` means a repair is unambiguous."""

    code: str
    position: int
    message: str
    severity: str = "error"  # "error" or "warning"
    repairable: bool = False
    excerpt: str = ""


@dataclass
class RawElement:
    start: int
    end: int
    type: str
    position: int  # offset of the element's first character
    text: str = ""  # the element as written
    modifiers: list["RawElement"] = field(default_factory=list)

    @property
    def usable(self) -> bool:
        """Whether it can become a model span (reversed or too-large ones are reported and left out)."""
        return self.start <= self.end <= MAX_SPAN_INDEX


@dataclass
class ScanResult:
    text: str
    substructures: list[list[RawElement]]
    issues: list[SpanIssue]

    @property
    def errors(self) -> list[SpanIssue]:
        return [i for i in self.issues if i.severity == "error"]

    @property
    def repairable(self) -> bool:
        return all(i.repairable for i in self.issues)

    def tasks(self) -> tuple[Task, ...]:
        """The structure as model objects; elements whose spans are reversed or too large are left out (and
        reported)."""
        out = []
        for sub in self.substructures:
            if not sub or not sub[0].usable:
                continue
            head, *rest = sub
            args = tuple(
                Argument(
                    span=Span(start=a.start, end=a.end),
                    type=a.type,
                    modifiers=tuple(
                        Modifier(span=Span(start=m.start, end=m.end), type=m.type)
                        for m in a.modifiers
                        if m.usable
                    ),
                )
                for a in rest
                if a.usable
            )
            out.append(Task(span=Span(start=head.start, end=head.end), type=head.type, arguments=args))
        return tuple(out)


def _lex(text: str) -> list[tuple[str, str, int]]:
    """(kind, value, position) for every lexeme; unknown characters become kind 'bad'."""
    out, pos = [], 0
    while pos < len(text):
        m = _LEXEME.match(text, pos)
        if m is None:
            out.append(("bad", text[pos], pos))
            pos += 1
            continue
        out.append((m.lastgroup, m.group(), pos))
        pos = m.end()
    return out


def _unexpected(char: str) -> str:
    if char.isdigit():
        name = unicodedata.name(char, "a digit")
        return f"non-ASCII digit {char!r} ({name}): span indices are written with the digits 0-9"
    return f"unexpected character {char!r}"


def _index(digits: str) -> int:
    """The value of an index as written; any index past :data:`MAX_SPAN_INDEX` reads as ``MAX_SPAN_INDEX + 1``
    (``int()`` of thousands of digits is slow, and refused past 4,300)."""
    return int(digits) if len(digits) <= _MAX_DIGITS else MAX_SPAN_INDEX + 1


def _whitespace_issues(text: str) -> list[SpanIssue]:
    issues = []
    if text != text.strip():
        issues.append(SpanIssue("TG102", 0 if text[:1].isspace() else len(text.rstrip()),
                                "leading or trailing whitespace", "warning", True, repr(text[:12])))
    for m in re.finditer(r"[^\S ]|(?<=\S)  +(?=\S)", text):
        issues.append(SpanIssue("TG102", m.start(), "stray whitespace (a tab or a run of spaces)",
                                "warning", True, repr(text[max(0, m.start() - 8) : m.end() + 8])))
    return issues


def scan_span_string(text: str, argument_types: frozenset[str] | None = None) -> ScanResult:
    """Read ``text`` tolerantly, collecting every defect.

    ``argument_types`` lets a missing ``;`` be repaired: when an element is directly followed by
    ``INT INT <argument type>``, the only reading is a new argument.
    """
    issues = _whitespace_issues(text)
    toks = [t for t in _lex(text) if t[0] != "ws"]
    subs: list[list[RawElement]] = [[]]
    i, n = 0, len(toks)

    def at(k: int) -> tuple[str, str, int]:
        return toks[k] if k < n else ("end", "", len(text))

    def excerpt(p: int) -> str:
        return text[max(0, p - 10) : p + 14]

    def fail(code: str, p: int, message: str, repairable: bool = False) -> None:
        issues.append(SpanIssue(code, p, message, "error", repairable, excerpt(p)))

    def read_triple(k: int) -> tuple[RawElement | None, int]:
        """INT INT WORD at k, or None with an issue (and the index to resume from)."""
        kinds = [at(k + j)[0] for j in range(3)]
        if kinds == ["int", "int", "word"]:
            s, e, w = at(k), at(k + 1), at(k + 2)
            el = RawElement(_index(s[1]), _index(e[1]), w[1], s[2], text[s[2] : w[2] + len(w[1])])
            too_large = [x for x in (s, e) if _index(x[1]) > MAX_SPAN_INDEX]
            for _, digits, p in too_large:
                shown = digits if len(digits) <= 24 else f"{digits[:20]}… ({len(digits)} digits)"
                fail("TG112", p, f"span index {shown} is past the largest a span may have ({MAX_SPAN_INDEX:,})")
            if el.end < el.start and not too_large:
                fail("TG111", s[2], f"reversed span {el.start} {el.end}: the end is before the start")
            return el, k + 3
        kind, value, p = at(k)
        wrong = next(j for j, want in enumerate(("int", "int", "word")) if kinds[j] != want)
        if kinds[wrong] == "bad":  # a stray character (a non-ASCII digit, say) is reported where it is
            kind, value, p = at(k + wrong)
        if kind == "end":
            fail("TG105", p, "element is incomplete: expected 'START END Type'")
        elif kind == "bad":
            fail("TG106", p, _unexpected(value))
        else:
            fail("TG105", p, f"malformed element: expected 'START END Type', found {value!r}")
        # resume at the next separator
        while at(k)[0] not in ("sep", "end"):
            k += 1
        return None, k

    expect_element = True
    while i <= n:
        kind, value, pos = at(i)
        if expect_element:
            if kind == "sep" or kind == "end":
                if kind == "end" and not any(subs):
                    fail("TG105", pos, "empty span string: an instruction needs at least one task")
                else:
                    fail("TG104", pos, "empty element: a separator with nothing after it", repairable=True)
                if kind == "end":
                    break
                if value == "|":
                    subs.append([])
                i += 1
                continue
            el, i = read_triple(i)
            if el is not None:
                subs[-1].append(el)
            expect_element = False
            continue
        # after an element: modifiers, then a separator or the end
        if kind == "dash":
            dash_pos = pos
            j = i + 1
            if at(j)[0] == "dash":
                fail("TG103", dash_pos, "doubled dash before a modifier ('--'); write '-START END Type'",
                     repairable=True)
                while at(j)[0] == "dash":
                    j += 1
            elif at(j)[0] == "int" and at(j)[2] > dash_pos + 1:
                issues.append(SpanIssue("TG101", dash_pos, "space after a modifier's dash; write '-6 6 Type'",
                                        "warning", True, excerpt(dash_pos)))
            mod, i = read_triple(j)
            if mod is not None and subs[-1]:
                subs[-1][-1].modifiers.append(mod)
            continue
        if kind == "sep":
            if value == "|":
                subs.append([])
            i += 1
            expect_element = True
            continue
        if kind == "end":
            break
        if kind == "int":
            nxt = at(i + 2)
            known_arg = argument_types is not None and nxt[0] == "word" and nxt[1] in argument_types
            fail("TG107", pos, "missing ';' between two elements", repairable=known_arg)
            expect_element = True
            continue
        if kind == "bad":
            fail("TG106", pos, _unexpected(value))
        else:
            fail("TG105", pos, f"unexpected {value!r} after an element: expected '-', ';', '|' or the end")
        while at(i)[0] not in ("sep", "end"):
            i += 1
    return ScanResult(text, [s for s in subs if s], issues)


def parse_span_string(text: str) -> tuple[Task, ...]:
    """Strict reader: whitespace is free, any other defect raises :class:`ParseError` at its position."""
    result = scan_span_string(text)
    errors = result.errors
    if errors:
        first = min(errors, key=lambda e: e.position)
        raise ParseError(first.message, text, first.position)
    return result.tasks()


_TYPE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _element(span: Span, type_: str) -> str:
    if not _TYPE_NAME.fullmatch(type_):
        raise ValueError(f"type {type_!r} cannot be written in a span string (letters, digits and '_' only)")
    return f"{span.start} {span.end} {type_}"


def write_span_string(tasks: tuple[Task, ...] | list[Task]) -> str:
    """The one canonical written form."""
    subs = []
    for t in tasks:
        parts = [_element(t.span, t.type)]
        for a in t.arguments:
            parts.append(_element(a.span, a.type) + "".join(f" -{_element(m.span, m.type)}" for m in a.modifiers))
        subs.append("; ".join(parts))
    return " | ".join(subs)


def repair_span_string(text: str, argument_types: frozenset[str] | None = None) -> tuple[str, list[SpanIssue]] | None:
    """The canonical string when every defect is unambiguously repairable, with the repairs made; else None."""
    result = scan_span_string(text, argument_types)
    if not result.repairable:
        return None
    return write_span_string(result.tasks()), result.issues

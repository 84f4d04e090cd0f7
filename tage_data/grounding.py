"""BIO grounding layers: reading chunks, building a layer from argument groundings, and the reverse.

An argument's grounding under a layer is the class of the chunk lying wholly inside its span (so
"master bedroom" and "bedroom" can both read one chunk on "bedroom"); an argument with no chunk inside
is grounded to the vocabulary's unknown label (``unk``). This is the
release's convention: every argument has one label in the seq2seq column, ``unk`` when no detector
class applies, and ``unk`` is never tagged in the BIO layer.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from .model import GroundingLayer, Span


@dataclass(frozen=True)
class Chunk:
    start: int
    end: int
    label: str

    @property
    def span(self) -> Span:
        return Span(start=self.start, end=self.end)


@dataclass(frozen=True)
class BioProblem:
    index: int
    code: str
    message: str


def bio_problems(tags: Sequence[str], classes: frozenset[str] | None = None) -> list[BioProblem]:
    """Malformed tags (not O/B-x/I-x), labels outside ``classes``, and an I-x not after B-x or I-x."""
    out: list[BioProblem] = []
    prev = "O"
    for i, tag in enumerate(tags):
        if tag == "O":
            prev = tag
            continue
        head, sep, label = tag.partition("-")
        if not sep or head not in ("B", "I") or not label:
            out.append(BioProblem(i, "TG401", f"tag {tag!r} is not O, B-<class> or I-<class>"))
            prev = "O"
            continue
        if classes is not None and label not in classes:
            out.append(BioProblem(i, "TG402", f"grounding label {label!r} is not in the vocabulary"))
        if head == "I" and prev not in (f"B-{label}", f"I-{label}"):
            out.append(BioProblem(i, "TG403", f"{tag} does not follow B-{label} or I-{label}"))
        prev = tag
    return out


def chunks(tags: Sequence[str]) -> list[Chunk]:
    """Chunks of a BIO sequence; a stray I-x starts a chunk (lenient, as conlleval does)."""
    out: list[Chunk] = []
    start, label = None, None
    for i, tag in enumerate([*tags, "O"]):
        head, _, lab = tag.partition("-")
        continues = head == "I" and lab == label and start is not None
        if not continues and start is not None:
            out.append(Chunk(start, i - 1, label))
            start, label = None, None
        if head in ("B", "I") and not continues and lab:
            start, label = i, lab
    return out


def tags_from_chunks(n_tokens: int, items: Iterable[tuple[Span, str]], unknown: str = "unk") -> tuple[tuple[str, ...], list[tuple[Span, str, str]]]:
    """A BIO layer from (span, label) pairs, and the pairs it cannot honour as (span, label, why).

    Innermost spans are tagged first, so nested arguments of one object ("master bedroom" and
    "bedroom") share one chunk. Every pair is then read back with :func:`grounding_of`; a pair that
    reads back differently (overlapping spans of different classes, or an ``unk`` argument around a
    grounded one) is a conflict.
    """
    items = list(dict.fromkeys(items))
    tags = ["O"] * n_tokens
    conflicts: list[tuple[Span, str, str]] = []
    for span, label in sorted(items, key=lambda x: (len(x[0]), x[0].start)):
        if label == unknown:
            continue
        if span.end >= n_tokens:
            conflicts.append((span, label, f"span {span} is outside the {n_tokens} tokens"))
            continue
        if _label_inside(tags, span, unknown) == label:
            continue
        if all(tags[i] == "O" for i in range(span.start, span.end + 1)):
            for i in range(span.start, span.end + 1):
                tags[i] = ("B-" if i == span.start else "I-") + label
    result = tuple(tags)
    for span, label in items:
        if span.end < n_tokens and (got := _label_inside(result, span, unknown)) != label:
            why = f"reads back as {got!r}: an overlapping argument is grounded differently"
            conflicts.append((span, label, why))
    return result, conflicts


def _label_inside(tags: Sequence[str], span: Span, unknown: str) -> str:
    """The class of the chunks lying wholly inside ``span`` (the last one when they differ)."""
    label, i = unknown, span.start
    while i <= span.end:
        tag = tags[i]
        if tag.startswith("B-"):
            lab, j = tag[2:], i + 1
            while j < len(tags) and tags[j] == f"I-{lab}":
                j += 1
            if j - 1 <= span.end:
                label = lab
            i = j
            continue
        i += 1
    return label


def grounding_of(layer: GroundingLayer | None, span: Span, unknown: str = "unk") -> str:
    """The class of the chunk(s) wholly inside ``span``, else ``unknown``."""
    if layer is None or span.end >= len(layer.tags):
        return unknown
    return _label_inside(layer.tags, span, unknown)


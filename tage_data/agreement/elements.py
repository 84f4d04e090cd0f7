"""What two annotators can agree on, taken out of an instruction: the items of each tier and the per-token labels.

An **item** is ``(labels, spans)``: the type names (and grounding class) it carries, and the token spans they sit
on, outermost first. Two items match *exactly* when both are equal and *relaxed* when the labels are equal and
every span of one overlaps the corresponding span of the other. The tiers nest as the paper scores them:

========== ========================================== ==============================================
tier       labels                                     spans
========== ========================================== ==============================================
task       (task type,)                               (task span,)
argument   (task type, argument type)                 (task span, argument span)
grounded   (task type, argument type, grounding)      (task span, argument span)
modifier   (task type, argument type, modifier type)  (task span, argument span, modifier span)
========== ========================================== ==============================================

Each task counts once per occurrence, each argument once per task it belongs to (a shared argument counts in
every task, as in the paper's scorer), so the items of one instruction are a multiset, kept as a sorted tuple:
two versions that differ only in the order of their tasks or arguments have equal tuples.

**Token labels** are one nominal label per token, for Krippendorff's alpha and Cohen's kappa: ``tasks`` (the task
types whose span covers the token), ``arguments`` (the argument types whose span covers it) and, per grounding
layer, ``grounding:<vocabulary>`` (the class of the chunk the token is in, without B-/I-). ``O`` where nothing
covers the token; several types on one token are joined with ``+`` in sorted order.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from ..grounding import grounding_of
from ..model import GroundingLayer, Instruction, Span, Task

TIERS = ("task", "argument", "grounded", "modifier")
TASKS_VIEW, ARGUMENTS_VIEW, GROUNDING_VIEW = "tasks", "arguments", "grounding:"
OUTSIDE = "O"

Item = tuple[tuple[str, ...], tuple[tuple[int, int], ...]]


def tier_items(tasks: Sequence[Task], layer: GroundingLayer | None, unknown: str = "unk") -> tuple[tuple[Item, ...], ...]:
    """The items of the four tiers (in :data:`TIERS` order), each a sorted tuple; ``layer`` grounds the
    arguments of the grounded tier (``unknown`` where it has no chunk inside the argument's span)."""
    task, argument, grounded, modifier = [], [], [], []
    ground: dict[Span, str] = {}  # a shared argument's span is grounded once
    for t in tasks:
        ts = (t.span.start, t.span.end)
        task.append(((t.type,), (ts,)))
        for a in t.arguments:
            spans = (ts, (a.span.start, a.span.end))
            argument.append(((t.type, a.type), spans))
            g = ground.get(a.span)
            if g is None:
                g = ground[a.span] = grounding_of(layer, a.span, unknown)
            grounded.append(((t.type, a.type, g), spans))
            for m in a.modifiers:
                modifier.append(((t.type, a.type, m.type), (*spans, (m.span.start, m.span.end))))
    return tuple(tuple(sorted(items)) for items in (task, argument, grounded, modifier))


def _covering(n: int, typed_spans: Iterable[tuple[str, Span]]) -> tuple[str, ...] | None:
    """None when nothing covers any token (the usual case in a queue not yet annotated: no work to do)."""
    cover: list[str] | None = None
    for type_, span in typed_spans:
        if cover is None:
            cover = [OUTSIDE] * n
        start, end = span.start, min(span.end, n - 1) + 1
        piece = cover[start:end]
        if piece.count(OUTSIDE) == len(piece):  # the usual case, in C: nothing there yet
            cover[start:end] = [type_] * len(piece)
        elif piece.count(type_) != len(piece):
            for i in range(start, end):
                c = cover[i]
                if c == OUTSIDE:
                    cover[i] = type_
                elif type_ not in c.split("+"):
                    cover[i] = "+".join(sorted({*c.split("+"), type_}))
    return None if cover is None else tuple(cover)


def token_labels(ins: Instruction) -> dict[str, tuple[str, ...]]:
    """View name -> one label per token (see the module docstring); a view with no label but ``O`` is left
    out (readers take a missing view as all ``O``)."""
    n = len(ins.tokens)
    out = {}
    if ins.tasks:
        out[TASKS_VIEW] = _covering(n, ((t.type, t.span) for t in ins.tasks))
        if (arguments := _covering(n, ((a.type, a.span) for t in ins.tasks for a in t.arguments))) is not None:
            out[ARGUMENTS_VIEW] = arguments
    for g in ins.grounding:
        if g.tags.count(OUTSIDE) != len(g.tags):
            out[GROUNDING_VIEW + g.vocabulary] = tuple(map(_CLASS_OF_TAG.__getitem__, g.tags))
    return out


class _ClassOfTag(dict):
    """BIO tag -> its class (``B-cup`` and ``I-cup`` -> ``cup``), remembered: a corpus uses few tags, millions of times."""

    def __missing__(self, tag: str) -> str:
        label = self[tag] = OUTSIDE if tag == OUTSIDE else tag.partition("-")[2] or tag
        return label


_CLASS_OF_TAG = _ClassOfTag()


def render_item(tier: str, item: Item, tokens: Sequence[str] | None = None) -> str:
    """``Placing 10-10 → Theme 3-4 "red mug" :cup`` — readable in a report; phrases when tokens are given."""
    labels, spans = item

    def at(type_: str, span: tuple[int, int]) -> str:
        where = f"{span[0]}-{span[1]}"
        if tokens is not None and span[1] < len(tokens):
            where += ' "' + " ".join(tokens[span[0]:span[1] + 1]) + '"'
        return f"{type_} {where}"

    parts = [at(labels[0], spans[0])]
    if tier in ("argument", "grounded", "modifier"):
        parts.append(at(labels[1], spans[1]))
    text = " → ".join(parts)
    if tier == "grounded":
        text += f" :{labels[2]}"
    elif tier == "modifier":
        text += " -" + at(labels[2], spans[2])
    return text


def type_of(tier: str, item: Item) -> str:
    """The type a per-type table files the item under: the task type for tasks, the argument type otherwise."""
    return item[0][0] if tier == "task" else item[0][1]

"""Suggestions: what a model proposes for an instruction, kept apart from what a person annotated.

A :class:`SuggestionLayer` sits beside the task layer and the grounding layers. It names the model that made
it (name and the sha256 of its weights file) and holds suggested tasks, each with its suggested arguments,
and suggested grounding chunks, every element with a ``score``: the model's calibrated confidence that the
element is right (for an argument: that it is right *in its task*). Nothing in the layer is an annotation:
scorers, exports and training read the task and grounding layers only.

Accepting a suggestion turns it into a normal element (:func:`accept`, :func:`accept_all`); rejecting one
removes it from the layer (:func:`reject`). The layer itself is never changed by accepting, and which of its
elements are still open is read off the instruction (:func:`pending`): a suggested task is *taken* when the task
layer holds a task of the same span and type (the n-th such task stands for the n-th such suggestion), an
argument when that task holds it, a chunk when the grounding layer has exactly that chunk. So a task a person
deletes after accepting it is suggested again, and the order in which suggestions are accepted does not matter:
accepted elements go where the layer's order puts them among the other taken ones.

All functions are pure: they return a new instruction and never change the one given, so an editor's undo
is the instruction from before (the annotator journals whole states).

The layer is the ``suggestions`` field of :class:`tage_data.model.Instruction` (model.py imports this module
just above Instruction, so only the types defined before it are imported here).
"""

from __future__ import annotations

import re
from collections import defaultdict, deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Annotated

from pydantic import ConfigDict, Field, TypeAdapter

# Only what model.py defines before Instruction: model.py imports this module just above Instruction.
from .findings import Finding
from .model import Argument, GroundingLayer, Span, Task

Score = Annotated[float, Field(ge=0.0, le=1.0)]
SHA256 = re.compile(r"^[0-9a-f]{64}$")


class _Value:
    """Frozen, slotted value objects, validated as fields of the layer (the data model's own pattern)."""

    __slots__ = ()
    __pydantic_config__ = ConfigDict(extra="forbid")


@dataclass(frozen=True, slots=True)
class SuggestedArgument(_Value):
    span: Span
    type: str
    score: Score


@dataclass(frozen=True, slots=True)
class SuggestedTask(_Value):
    span: Span
    type: str
    score: Score
    arguments: tuple[SuggestedArgument, ...] = ()


@dataclass(frozen=True, slots=True)
class SuggestedChunk(_Value):
    """A grounding chunk: the tokens ``span`` name an object of the detector class ``label``."""

    span: Span
    label: str
    score: Score


@dataclass(frozen=True, slots=True)
class SuggestionModel(_Value):
    """The model a layer came from: ``sha256`` is the hex digest of its weights file (``model.safetensors``)."""

    name: str
    sha256: Annotated[str, Field(pattern=SHA256.pattern)]
    calibrated: bool = False  # scores came through temperatures fitted on a dev split

    def __post_init__(self) -> None:
        if not SHA256.match(self.sha256):
            raise ValueError(f"sha256 {self.sha256!r} is not 64 lowercase hex digits")


@dataclass(frozen=True, slots=True)
class SuggestionLayer(_Value):
    """A model's suggestions for one instruction.

    ``vocabulary`` is the detector vocabulary of the chunks (``name@version``); ``score`` is the instruction's
    confidence, the lowest score of its elements when it was suggested (0 when the model found nothing), kept
    as it was while elements are accepted or rejected, so that a queue sorted by it stays put.
    """

    model: SuggestionModel
    score: Score
    vocabulary: str | None = None
    tasks: tuple[SuggestedTask, ...] = ()
    chunks: tuple[SuggestedChunk, ...] = ()


def dump_layer(layer: SuggestionLayer) -> dict:
    """The layer as JSON data (what the canonical line holds under ``"suggestions"``)."""
    return _LAYER.dump_python(layer, mode="json", exclude_defaults=True)


def load_layer(data: dict) -> SuggestionLayer:
    """A layer from JSON data; pydantic's ValidationError when it is not one."""
    return _LAYER.validate_python(data)


def layer_score(tasks: Sequence[SuggestedTask], chunks: Sequence[SuggestedChunk]) -> float:
    """The instruction's confidence: the lowest element score; 0 when there is no element at all."""
    scores = [t.score for t in tasks] + [a.score for t in tasks for a in t.arguments] + [c.score for c in chunks]
    return min(scores) if scores else 0.0


_LAYER = TypeAdapter(SuggestionLayer)


# -- carrying the layer on an instruction --------------------------------------------------------------------
def with_suggestions(ins, layer: SuggestionLayer | None):
    """``ins`` carrying ``layer`` (None: without a layer)."""
    return ins.model_copy(update={"suggestions": layer})


def without_suggestions(ins):
    """The plain instruction: what exports and training see unless they ask for the layer."""
    return ins.model_copy(update={"suggestions": None}) if ins.suggestions is not None else ins


def as_suggestions(ins, model: SuggestionModel, vocabulary: str | None = None, score: float = 1.0) -> SuggestionLayer:
    """The instruction's own tasks, arguments and grounding chunks (of ``vocabulary``) as suggestions, all
    with ``score``: what a perfect model would suggest. Modifiers are outside a model's suggestions."""
    from .grounding import chunks

    tasks = tuple(SuggestedTask(span=t.span, type=t.type, score=score, arguments=tuple(
        SuggestedArgument(span=a.span, type=a.type, score=score) for a in t.arguments)) for t in ins.tasks)
    layer = ins.layer(vocabulary) if vocabulary else None
    found = tuple(SuggestedChunk(span=c.span, label=c.label, score=score) for c in chunks(layer.tags)) if layer else ()
    return SuggestionLayer(model=model, score=layer_score(tasks, found) if (tasks or found) else score,
                           vocabulary=layer.vocabulary if layer else vocabulary, tasks=tasks, chunks=found)


# -- addressing, accepting, rejecting ------------------------------------------------------------------------
@dataclass(frozen=True)
class Ref:
    """Where a suggestion is in its layer: a task (``task=i``), one of its arguments (``task=i, argument=k``)
    or a grounding chunk (``chunk=c``); all 0-based."""

    task: int | None = None
    argument: int | None = None
    chunk: int | None = None

    def __post_init__(self) -> None:
        if (self.task is None) == (self.chunk is None) or (self.argument is not None and self.task is None):
            raise ValueError(f"{self!r}: give task (and optionally argument), or chunk")


def _layer(ins) -> SuggestionLayer:
    layer = ins.suggestions
    if layer is None:
        raise LookupError(f"instruction {ins.id} has no suggestions")
    return layer


def element(ins, ref: Ref) -> SuggestedTask | SuggestedArgument | SuggestedChunk:
    layer = _layer(ins)
    try:
        if ref.chunk is not None:
            return layer.chunks[ref.chunk]
        task = layer.tasks[ref.task]
        return task if ref.argument is None else task.arguments[ref.argument]
    except IndexError:
        raise LookupError(f"instruction {ins.id}: no suggestion at {ref}") from None


def _key(x) -> tuple:
    return (x.span.start, x.span.end, x.type)


def _matches(present: Sequence, suggested: Sequence) -> list[int | None]:
    """For each present element, the suggestion it stands for: the n-th present element of a (span, type)
    stands for the n-th suggestion of that (span, type); elements beyond those are a person's own (None)."""
    queues: dict[tuple, deque[int]] = defaultdict(deque)
    for i, s in enumerate(suggested):
        queues[_key(s)].append(i)
    return [queues[_key(p)].popleft() if queues[_key(p)] else None for p in present]


def _position(ranks: Sequence[int | None], rank: int) -> int:
    """Where the element standing for suggestion ``rank`` goes: after the last taken element of a lower rank,
    else before the first of a higher one, else at the end."""
    before = [p for p, r in enumerate(ranks) if r is not None and r < rank]
    if before:
        return before[-1] + 1
    after = [p for p, r in enumerate(ranks) if r is not None and r > rank]
    return after[0] if after else len(ranks)


def _first_open(suggested: Sequence, taken: set[int], i: int) -> int | None:
    """The first open suggestion with the key of suggestion ``i`` (identical elements are interchangeable)."""
    key = _key(suggested[i])
    return next((j for j, s in enumerate(suggested) if j not in taken and _key(s) == key), None)


def _task_of(ins, layer: SuggestionLayer, i: int) -> int | None:
    """Index in the task layer of the task standing for suggested task ``i``, or None."""
    ranks = _matches(ins.tasks, layer.tasks)
    return ranks.index(i) if i in ranks else None


def _accept_task(ins, layer: SuggestionLayer, i: int):
    ranks = _matches(ins.tasks, layer.tasks)
    j = _first_open(layer.tasks, {r for r in ranks if r is not None}, i)
    if j is None:
        return ins
    s = layer.tasks[j]
    pos = _position(ranks, j)
    tasks = (*ins.tasks[:pos], Task(span=s.span, type=s.type), *ins.tasks[pos:])
    return ins.model_copy(update={"tasks": tasks})


def _accept_argument(ins, layer: SuggestionLayer, i: int, k: int):
    while (ti := _task_of(ins, layer, i)) is None:  # its task first (and any identical one before it)
        ins = _accept_task(ins, layer, i)
    task, suggested = ins.tasks[ti], layer.tasks[i].arguments
    ranks = _matches(task.arguments, suggested)
    j = _first_open(suggested, {r for r in ranks if r is not None}, k)
    if j is None:
        return ins
    pos = _position(ranks, j)
    args = (*task.arguments[:pos], Argument(span=suggested[j].span, type=suggested[j].type), *task.arguments[pos:])
    tasks = (*ins.tasks[:ti], task.model_copy(update={"arguments": args}), *ins.tasks[ti + 1:])
    return ins.model_copy(update={"tasks": tasks})


def _grounding_layer(ins, vocabulary: str) -> tuple[int | None, GroundingLayer]:
    """The position and the grounding layer of exactly ``vocabulary`` (name@version); (None, an all-``O`` one)
    when there is none."""
    for gi, g in enumerate(ins.grounding):
        if g.vocabulary == vocabulary:
            return gi, g
    return None, GroundingLayer(vocabulary=vocabulary, tags=("O",) * len(ins.tokens))


def _with_grounding(ins, gi: int | None, layer: GroundingLayer):
    grounding = (*ins.grounding, layer) if gi is None else (*ins.grounding[:gi], layer, *ins.grounding[gi + 1:])
    return ins.model_copy(update={"grounding": grounding})


def _chunk_taken(ins, layer: SuggestionLayer, c: SuggestedChunk) -> bool:
    from .grounding import chunks

    if layer.vocabulary is None:
        return False
    _, g = _grounding_layer(ins, layer.vocabulary)
    return any(x.span == c.span and x.label == c.label for x in chunks(g.tags))


def _accept_chunk(ins, layer: SuggestionLayer, c: SuggestedChunk):
    if layer.vocabulary is None:
        raise LookupError(f"instruction {ins.id}: the suggestion layer names no vocabulary for its chunks")
    gi, g = _grounding_layer(ins, layer.vocabulary)
    tags = list(g.tags)
    s, e = c.span.start, c.span.end
    tags[s: e + 1] = [f"B-{c.label}", *(f"I-{c.label}" for _ in range(e - s))]
    if e + 1 < len(tags) and tags[e + 1].startswith("I-"):  # the rest of a chunk this one cut into starts anew
        tags[e + 1] = "B-" + tags[e + 1][2:]
    return _with_grounding(ins, gi, g.model_copy(update={"tags": tuple(tags)}))


def accept(ins, ref: Ref):
    """``ins`` with the suggestion at ``ref`` turned into a normal element (a taken one changes nothing).

    An argument goes into the task standing for its suggested task, which is accepted first when it is not
    taken yet; a chunk is written into the grounding layer of the layer's vocabulary (created all ``O`` when
    missing), overwriting what its tokens had."""
    layer = _layer(ins)
    found = element(ins, ref)
    if ref.chunk is not None:
        return ins if _chunk_taken(ins, layer, found) else _accept_chunk(ins, layer, found)
    if ref.argument is None:
        return _accept_task(ins, layer, ref.task)
    return _accept_argument(ins, layer, ref.task, ref.argument)


def pending(ins) -> list[Ref]:
    """The suggestions still open, in display order: each task, then its arguments; then the chunks."""
    layer = ins.suggestions
    if layer is None:
        return []
    out: list[Ref] = []
    ranks = _matches(ins.tasks, layer.tasks)
    for i, s in enumerate(layer.tasks):
        ti = ranks.index(i) if i in ranks else None
        if ti is None:
            out.append(Ref(task=i))
        arg_ranks = _matches(ins.tasks[ti].arguments, s.arguments) if ti is not None else []
        out += [Ref(task=i, argument=k) for k in range(len(s.arguments)) if k not in arg_ranks]
    out += [Ref(chunk=c) for c, ch in enumerate(layer.chunks) if not _chunk_taken(ins, layer, ch)]
    return out


def accept_all(ins):
    """Every open suggestion accepted; the layer's vocabulary also gets its grounding layer (all ``O`` where no
    chunk is suggested: the model's tagging says there is no object there)."""
    layer = ins.suggestions
    if layer is None:
        return ins
    for ref in pending(ins):
        ins = accept(ins, ref)
    if layer.vocabulary:
        gi, g = _grounding_layer(ins, layer.vocabulary)
        if gi is None:
            ins = _with_grounding(ins, gi, g)
    return ins


def reject(ins, ref: Ref):
    """``ins`` without the suggestion at ``ref`` (a task goes with its suggested arguments); the task and
    grounding layers are not touched."""
    layer = _layer(ins)
    element(ins, ref)  # it must exist
    if ref.chunk is not None:
        layer = _replace_layer(layer, chunks=layer.chunks[:ref.chunk] + layer.chunks[ref.chunk + 1:])
    elif ref.argument is None:
        layer = _replace_layer(layer, tasks=layer.tasks[:ref.task] + layer.tasks[ref.task + 1:])
    else:
        t = layer.tasks[ref.task]
        t = SuggestedTask(span=t.span, type=t.type, score=t.score,
                          arguments=t.arguments[:ref.argument] + t.arguments[ref.argument + 1:])
        layer = _replace_layer(layer, tasks=(*layer.tasks[:ref.task], t, *layer.tasks[ref.task + 1:]))
    return with_suggestions(ins, layer)


def _replace_layer(layer: SuggestionLayer, **changes) -> SuggestionLayer:
    import dataclasses

    return dataclasses.replace(layer, **changes)


# -- validation ----------------------------------------------------------------------------------------------
# Codes of the layer's problems (TG9xx), for tage_data.findings.CODES: code -> (severity, short name).
def check_suggestions(ins, inv, vocab_loader: Callable | None = None) -> list[Finding]:
    """The problems of the suggestion layer of ``ins``; none when it has no layer.

    ``inv`` is a :class:`tage_data.inventory.Inventory`; ``vocab_loader(key)`` gives a vocabulary or None
    (default :func:`tage_data.inventory.find_vocabulary`)."""
    from .inventory import find_vocabulary

    layer = ins.suggestions
    if layer is None:
        return []
    vocab_loader = vocab_loader or find_vocabulary
    n = len(ins.tokens)
    out: list[Finding] = []

    def finding(code: str, message: str, **kw) -> None:
        out.append(Finding("", 0, code, f"suggestions of {layer.model.name}: {message}", **kw))

    def in_range(span: Span, what: str) -> bool:
        if span.end < n:
            return True
        finding("TG901", f"{what} span {span} is outside the {n} tokens (0..{n - 1})", text=str(span),
                fix="spans are 0-based and inclusive; suggest again with `tage preannotate`")
        return False

    def known(name: str, kind: str, names: frozenset[str], what: str) -> None:
        if name not in names:
            finding("TG902", f"{what}: unknown {kind} type {name!r}", text=name,
                    fix=f"use a {kind} type from schemas/inventory (tage inventory --kind {kind})")

    seen_tasks: set = set()
    for ti, t in enumerate(layer.tasks):
        what = f"suggested task {ti + 1} ({t.type})"
        in_range(t.span, what)
        known(t.type, "task", inv.task_set, what)
        seen_args: set = set()
        for ai, a in enumerate(t.arguments):
            awhat = f"{what}, argument {ai + 1} ({a.type})"
            in_range(a.span, awhat)
            known(a.type, "argument", inv.argument_set, awhat)
            if _key(a) in seen_args:
                finding("TG906", f"{awhat} repeats an argument suggested for the same task")
            seen_args.add(_key(a))
        if t in layer.tasks[:ti]:
            finding("TG906", f"{what} repeats an earlier suggested task exactly")
        seen_tasks.add(_key(t))

    if layer.chunks:
        vocab = vocab_loader(layer.vocabulary) if layer.vocabulary else None
        if vocab is None:
            finding("TG904", f"chunks are suggested for {'no vocabulary' if not layer.vocabulary else repr(layer.vocabulary)}",
                    fix="the layer's vocabulary must be a detector vocabulary in schemas/vocabularies")
        spans: list[Span] = []
        for ci, c in enumerate(layer.chunks):
            what = f"suggested chunk {ci + 1} ({c.label})"
            ok = in_range(c.span, what)
            if vocab is not None and c.label not in vocab.class_names:
                finding("TG903", f"{what}: label {c.label!r} is not in {vocab.key}", text=c.label)
            for cj, other in enumerate(spans):
                if other.overlaps(c.span):
                    finding("TG905", f"{what} overlaps suggested chunk {cj + 1} ({other} vs {c.span})",
                            fix="a BIO layer cannot hold both; keep one")
                    break
            if ok:
                spans.append(c.span)
    if ins.status.value == "done" and not out and pending(ins):
        finding("TG907", f"{len(pending(ins))} suggestion(s) neither accepted nor rejected",
                fix="accept (y, A) or reject (x) them in `tage annotate`, or ignore: they are not annotations")
    return out

"""The tagE data model.

An :class:`Instruction` carries two independent layers, as in the paper:

* the *task layer* — an ordered list of :class:`Task`, each a token span with a task type and its own
  :class:`Argument` list (each argument a span + type, optionally with :class:`Modifier`);
* zero or more *grounding layers* — one BIO tag per token against a named detector vocabulary
  (:class:`GroundingLayer`). Changing a grounding layer never touches the task layer.

Spans are 0-based and inclusive over the whitespace-split tokens. Types are kept as plain strings so that
a corpus with unknown or mis-cased types can still be loaded and *reported* by the validator; the
inventories in ``schemas/`` say which names are valid.

Sharing needs no special construct: the same span may appear as an argument of several tasks, or twice in
one task with two types; a pronoun is annotated by pointing at its antecedent's span (the release's
convention), so coreference is just an argument whose span lies elsewhere in the sentence.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from datetime import datetime
from enum import Enum
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, Strict, field_validator

from .jsonfile import key_occurrences, reject_duplicate_keys
from .names import SafeName

# Span indices count whitespace tokens. No instruction has a million of them: a larger index is a typo or hostile
# input, and one past 2**63 overflows every fixed-width integer downstream (numpy, Arrow, the HF export).
MAX_TOKENS = 1_000_000
MAX_SPAN_INDEX = MAX_TOKENS - 1

# Integers in the canonical format are JSON integers: "0", 0.0 and true are refused, not coerced.
TokenIndex = Annotated[int, Strict(), Field(ge=0, le=MAX_SPAN_INDEX)]


class Status(str, Enum):
    """Where an instruction is in annotation: ``todo`` (untouched), ``in_progress``, ``done``, or ``needs_review``
    (a person must look: an importer's unresolved problem, an annotator's doubt, a disagreement to adjudicate)."""

    todo = "todo"
    in_progress = "in_progress"
    done = "done"
    needs_review = "needs_review"


class _Value:
    """Immutable value objects of the task and grounding layers.

    They are slotted stdlib dataclasses rather than pydantic models because an instruction holds a dozen
    of them: pydantic still validates them as fields of :class:`Instruction` (types, ``ge=0``, extra keys
    forbidden), at a third of the cost of nested models, which keeps corpus reading fast.
    """

    __slots__ = ()
    __pydantic_config__ = ConfigDict(extra="forbid")

    def model_copy(self, *, update: dict[str, Any] | None = None):
        return dataclasses.replace(self, **(update or {}))


@dataclass(frozen=True, slots=True)
class Span(_Value):
    """Inclusive token range ``[start, end]``."""

    start: TokenIndex
    end: TokenIndex

    def __post_init__(self) -> None:
        if self.start < 0:
            raise ValueError(f"span start {self.start} is negative")
        if self.end < self.start:
            raise ValueError(f"span end {self.end} is before its start {self.start}")
        if self.end > MAX_SPAN_INDEX:
            raise ValueError(f"span end {self.end} is past the largest token index, {MAX_SPAN_INDEX:,}")

    def __len__(self) -> int:
        return self.end - self.start + 1

    def overlaps(self, other: "Span") -> bool:
        return self.start <= other.end and other.start <= self.end

    def phrase(self, tokens: list[str]) -> str:
        return " ".join(tokens[self.start : self.end + 1])

    def __str__(self) -> str:
        return f"{self.start} {self.end}"


@dataclass(frozen=True, slots=True)
class Modifier(_Value):
    """A qualifier attached to an argument (e.g. ``-4 4 Relation``: the word ``top`` in "on top of")."""

    span: Span
    type: str


@dataclass(frozen=True, slots=True)
class Argument(_Value):
    span: Span
    type: str
    modifiers: tuple[Modifier, ...] = ()


@dataclass(frozen=True, slots=True)
class Task(_Value):
    span: Span
    type: str
    arguments: tuple[Argument, ...] = ()


@dataclass(frozen=True, slots=True)
class GroundingLayer(_Value):
    """One BIO tag per token (``O``, ``B-<class>``, ``I-<class>``) against ``vocabulary``.

    ``vocabulary`` names a detector vocabulary in ``schemas/vocabularies`` as ``name@version``.
    """

    vocabulary: str
    tags: tuple[str, ...]


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Provenance(_Frozen):
    """Where an instruction came from: the source corpus, its id, file and row there, and corpus-specific
    extras (e.g. an ALFRED trial's task type)."""

    corpus: str
    original_id: str | None = None
    file: str | None = None
    row: Annotated[int, Strict()] | None = None
    extra: dict[str, Any] = Field(default_factory=dict)


from .suggestions import SuggestionLayer  # noqa: E402  (it builds on the types above)


class Instruction(BaseModel):
    """One instruction with its task layer, grounding layers and, apart from both, a model's suggestions."""

    model_config = ConfigDict(extra="forbid", validate_assignment=False)

    id: str = Field(min_length=1)
    text: str
    tokens: tuple[str, ...]
    tasks: tuple[Task, ...] = ()
    grounding: tuple[GroundingLayer, ...] = ()
    split: SafeName | None = None  # it names the split's file: a plain file name, never a path
    status: Status = Status.todo
    provenance: Provenance | None = None
    annotator: str | None = None
    updated_at: Annotated[datetime, Strict()] | None = None  # an ISO 8601 string in JSON, never a number
    notes: tuple[str, ...] = ()
    suggestions: SuggestionLayer | None = None  # what a model proposes: never an annotation (tage_data.suggestions)

    @field_validator("tokens")
    @classmethod
    def _no_blank_tokens(cls, tokens: tuple[str, ...]) -> tuple[str, ...]:
        if " ".join(tokens).split() != list(tokens):  # one C-level pass; the loop only finds the culprit
            for i, tok in enumerate(tokens):
                if not tok or tok.split() != [tok]:
                    raise ValueError(f"token {i} ({tok!r}) is empty or contains whitespace")
        return tokens

    def layer(self, vocabulary: str) -> GroundingLayer | None:
        """The grounding layer for ``vocabulary`` (``name@version``, or just ``name``)."""
        for g in self.grounding:
            if g.vocabulary == vocabulary or g.vocabulary.split("@", 1)[0] == vocabulary:
                return g
        return None

    def phrase(self, span: Span) -> str:
        return span.phrase(list(self.tokens))

    @property
    def is_multi_task(self) -> bool:
        return len(self.tasks) > 1


def tokenize(text: str) -> tuple[str, ...]:
    """The tagE tokenisation: any run of whitespace separates tokens."""
    return tuple(text.split())


def json_key_count(ins: Instruction) -> int:
    """The number of distinct keys of the JSON object ``ins`` was read from, or fewer (an optional empty list,
    ``"arguments": []``, may or may not have been written)."""
    n = len(ins.model_fields_set) + 2 * len(ins.grounding)
    for t in ins.tasks:
        n += 4 + (t.arguments != ())  # span (start, end), type, arguments
        for a in t.arguments:
            n += 4 + (a.modifiers != ()) + 4 * len(a.modifiers)
    p = ins.provenance
    if p is not None:
        n += len(p.model_fields_set) + _nested_keys(p.extra)
    return n


def _nested_keys(value: Any) -> int:
    if isinstance(value, dict):
        return len(value) + sum(_nested_keys(v) for v in value.values())
    if isinstance(value, list):
        return sum(_nested_keys(v) for v in value)
    return 0


def may_repeat_a_key(raw: str | bytes, ins: Instruction) -> bool:
    """False when the JSON line ``ins`` was parsed from surely holds no key twice in an object: it has no more key
    occurrences than ``ins`` has distinct keys. A repeated key parses (the last value wins), so finding one needs
    a second parse; this test (a few microseconds, against the parse's twenty) spares every line tage wrote."""
    keys = json_key_count(ins)
    if raw.count(b":" if isinstance(raw, bytes) else ":") <= keys:  # every colon ends a key: the usual case
        return False
    occurrences = key_occurrences(raw)
    return occurrences is None or occurrences > keys


def reject_repeated_keys(raw: str | bytes, ins: Instruction, *, file: str | None = None, line: int | None = None) -> None:
    """A clear :class:`~tage_data.errors.InputError` when the line ``ins`` was parsed from repeats a key."""
    if may_repeat_a_key(raw, ins):
        reject_duplicate_keys(raw, file=file, line=line)

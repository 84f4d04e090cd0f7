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

from pydantic import BaseModel, ConfigDict, Field, field_validator


class Status(str, Enum):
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

    start: Annotated[int, Field(ge=0)]
    end: Annotated[int, Field(ge=0)]

    def __post_init__(self) -> None:
        if self.start < 0:
            raise ValueError(f"span start {self.start} is negative")
        if self.end < self.start:
            raise ValueError(f"span end {self.end} is before its start {self.start}")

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
    corpus: str
    original_id: str | None = None
    file: str | None = None
    row: int | None = None
    extra: dict[str, Any] = Field(default_factory=dict)


class Instruction(BaseModel):
    """One instruction with its task layer and grounding layers."""

    model_config = ConfigDict(extra="forbid", validate_assignment=False)

    id: str = Field(min_length=1)
    text: str
    tokens: tuple[str, ...]
    tasks: tuple[Task, ...] = ()
    grounding: tuple[GroundingLayer, ...] = ()
    split: str | None = None
    status: Status = Status.todo
    provenance: Provenance | None = None
    annotator: str | None = None
    updated_at: datetime | None = None
    notes: tuple[str, ...] = ()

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

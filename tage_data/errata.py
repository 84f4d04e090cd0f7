"""Errata: reviewed corrections of a published corpus's annotations, applied at import (``--errata``).

The importers repair only what is unambiguous in the form of a row (tage_data/converters/release.py). What
a row *says* can be wrong too, in ways a rule cannot settle: the tagE release grounds the word "closest" as
a `closet` and leaves the thing meant ungrounded, or grounds a block as a `person`. The validator's opt-in
checks find such rows (``tage validate --grounding-names``, TG407-TG409); a person decides, and the decision is
written down as an erratum, the way a dataset's maintainers publish corrections beside a release:

* ``id``: the instruction it corrects, ``finding``: the validator code that showed it, ``why``: the reason;
* ``arguments``: argument spans to move, ``{"task": 1, "argument": 2, "from": [11, 11], "to": [8, 8]}``
  (task and argument counted from 1, as the validator's messages count them; tokens from 0);
* ``tags``: grounding tags to change, ``{"vocabulary": "tage-release@1", "token": 8, "from": "O", "to": "B-cd"}``.

Every change names what it expects to find, so an erratum written for one version of a corpus cannot silently
change another: a mismatch, an unknown id, or an erratum left unused stops the import, and nothing is
written. The corrected instruction passes the same data model as any other, and each erratum applied is logged
in the corpus's ``repairs.jsonl`` with the action ``corrected``. The errata that ship with tagE are in
``corpora/recipes/errata/`` and contain no sentence of the corpus: ids, token indices, tags, and reasons that
quote a word at most.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from .errors import InputError
from .findings import CODES
from .grounding import bio_problems
from .inventory import find_vocabulary
from .jsonfile import load_json
from .model import GroundingLayer, Instruction, Span
from .names import check_file_name
from .resources import recipes_dir

ERRATA_FOLDER = "errata"


class _Strict(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", strict=True)


class ArgumentMove(_Strict):
    task: Annotated[int, Field(ge=1)]
    argument: Annotated[int, Field(ge=1)]
    from_: Annotated[tuple[int, int], Field(alias="from")]
    to: tuple[int, int]


class TagChange(_Strict):
    vocabulary: str
    token: Annotated[int, Field(ge=0)]
    from_: Annotated[str, Field(alias="from")]
    to: str


class Erratum(_Strict):
    id: str
    finding: str
    why: Annotated[str, Field(min_length=1)]
    arguments: tuple[ArgumentMove, ...] = ()
    tags: tuple[TagChange, ...] = ()


class Errata(_Strict):
    corpus: str
    upstream: str = ""
    description: str = ""
    entries: tuple[Erratum, ...]

    def by_id(self) -> dict[str, Erratum]:
        return {e.id: e for e in self.entries}


def bundled_errata(corpus: str) -> Path:
    """The errata file that ships with tagE for ``corpus`` (it may not exist). ``corpus`` is a user's ``--name``:
    a plain file name or an :class:`InputError`, never a path out of the errata folder."""
    return recipes_dir() / ERRATA_FOLDER / f"{check_file_name(corpus, 'corpus name')}.json"


def load_errata(path: Path | str) -> Errata:
    path = Path(path)
    data = load_json(path, what="errata file", fix="see corpora/recipes/errata/ for the format")
    try:
        errata = Errata.model_validate_json(json.dumps(data))  # JSON mode: strict types, arrays for tuples
    except ValidationError as e:
        first = e.errors()[0]
        where = ".".join(str(x) for x in first["loc"])
        raise InputError(f"not an errata file: {where}: {first['msg']} ({e.error_count()} problem(s))",
                         file=str(path), fix="see tage_data/errata.py for the format") from None
    seen: set[str] = set()
    for n, e in enumerate(errata.entries, 1):
        if e.id in seen:
            raise InputError(f"entry {n} corrects {e.id} a second time", file=str(path),
                             fix="put all corrections of one instruction in one entry")
        seen.add(e.id)
        if e.finding not in CODES:
            raise InputError(f"entry {n} ({e.id}): {e.finding!r} is not a finding code", file=str(path),
                             fix="name the code `tage validate --list-codes` prints for what it corrects")
        if not e.arguments and not e.tags:
            raise InputError(f"entry {n} ({e.id}) changes nothing", file=str(path), fix="add arguments or tags")
    return errata


def apply_erratum(ins: Instruction, erratum: Erratum, source: str) -> Instruction:
    """``ins`` corrected; raises :class:`InputError` (naming ``source``, the errata file) when the instruction is
    not the one the erratum was written for."""

    def mismatch(what: str, expected: object, found: object) -> InputError:
        return InputError(f"the erratum for {ins.id} does not fit it: {what} should be {expected!r}, is {found!r}",
                          file=source, fix="the errata are for another version of the corpus: import without "
                          "--errata, or correct the entry")

    tasks = [list(t.arguments) for t in ins.tasks]
    for m in erratum.arguments:
        if m.task > len(tasks) or m.argument > len(tasks[m.task - 1]):
            raise mismatch(f"task {m.task}, argument {m.argument}", "present", "absent")
        arg = tasks[m.task - 1][m.argument - 1]
        if (arg.span.start, arg.span.end) != m.from_:
            raise mismatch(f"the span of task {m.task}, argument {m.argument}", list(m.from_),
                           [arg.span.start, arg.span.end])
        if not 0 <= m.to[0] <= m.to[1] < len(ins.tokens):
            raise mismatch(f"the new span of task {m.task}, argument {m.argument}",
                           f"inside the {len(ins.tokens)} tokens", list(m.to))
        tasks[m.task - 1][m.argument - 1] = arg.model_copy(update={"span": Span(start=m.to[0], end=m.to[1])})
    layers = {g.vocabulary: list(g.tags) for g in ins.grounding}
    for c in erratum.tags:
        tags = layers.get(c.vocabulary)
        if tags is None:
            raise mismatch("a grounding layer", c.vocabulary, sorted(layers))
        found = tags[c.token] if c.token < len(tags) else "no token"
        if found != c.from_:
            raise mismatch(f"the {c.vocabulary} tag of token {c.token}", c.from_, found)
        tags[c.token] = c.to
    for vocabulary in {c.vocabulary for c in erratum.tags}:  # only the layers it changed: a layer that was
        vocab = find_vocabulary(vocabulary)                     # already broken is the validator's to report
        problems = bio_problems(layers[vocabulary], vocab.class_names if vocab else None)
        if problems:
            raise InputError(f"the erratum for {ins.id} breaks its {vocabulary} layer: token {problems[0].index}: "
                             f"{problems[0].message}", file=source, fix="correct the entry's tags")
    corrected = ins.model_copy(update={
        "tasks": tuple(t.model_copy(update={"arguments": tuple(args)}) for t, args in zip(ins.tasks, tasks)),
        "grounding": tuple(GroundingLayer(vocabulary=g.vocabulary, tags=tuple(layers[g.vocabulary]))
                           for g in ins.grounding)})
    return Instruction.model_validate(corrected.model_dump())  # the data model's own checks, as for any record

"""``tage merge``: one corpus from several annotators' copies, with nothing anyone annotated lost.

Per instruction (matched by id), over the copies someone worked on (status other than ``todo``):

* one such copy: it is taken as it is;
* all copies equal (the same tasks, arguments, modifiers and grounding chunks, in any order): taken once, status
  ``done`` unless a copy is still ``in_progress`` or flagged ``needs_review``;
* otherwise the instruction becomes ``needs_review``. Its task and grounding layers are the *proposal* of the
  strategy, and every copy is kept as an **alternative** for adjudication:

  - ``agreed``: the elements every copy has (a task, an argument of a task both have, a modifier, a chunk);
  - ``majority``: the elements more than half the copies have (with two copies, the same as ``agreed``);
  - ``prefer=NAME``: NAME's copy (``majority`` where NAME did not work on the instruction).

  A proposal with no task at all (nobody agreed on anything) would be an instruction marked needs_review with
  no tasks, which the validator rejects (TG603); the first copy with tasks is proposed instead, and the record
  says so.

The alternatives live in ``provenance.extra["merge"]`` (:data:`MERGE_KEY`) until the data model has a typed
place for them; :func:`alternatives_of` reads them back as instructions, :func:`support` says which copies
have each element, and :func:`take_version` resolves an instruction to one copy (recording whose it kept) —
the pieces an adjudication screen needs. The record::

    {"format": "tage-merge/1", "strategy": "agreed", "annotators": ["ana", "ben"],
     "proposal": "agreed elements" | "majority elements" | "version of ana" | "version of ana (nothing agreed)",
     "alternatives": [{"name": "ana", "tasks": [...], "grounding": [...], "status": "done",
                       "annotator": ..., "updated_at": ..., "notes": [...]}, ...],   # only on a disagreement
     "previous": {...}}                                                                # an earlier merge's record

``tasks`` and ``grounding`` are exactly the corpus format's fields (``text`` and ``tokens`` too, when a copy's
text differs), so ``Instruction.model_validate`` reads an alternative back.
"""

from __future__ import annotations

import dataclasses
import json
import tempfile
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

from ..corpus import CORPUS_OUTPUT, load_manifest_or_none, write_corpus
from ..errors import TageError
from ..grounding import chunks, tags_from_chunks
from ..inventory import DEFAULT_VOCABULARY, find_vocabulary
from ..model import GroundingLayer, Instruction, Provenance, Status, Task
from ..output_guard import check_output
from .corpora import corpus_names, index_corpus, is_annotated
from .elements import TIERS, Item, tier_items

MERGE_KEY = "merge"
FORMAT = "tage-merge/1"
REPORT_FILE = "merge.json"
STRATEGIES = ("agreed", "majority", "prefer=NAME")
_ALTERNATIVE_FIELDS = ("tasks", "grounding", "status", "annotator", "updated_at", "notes")


@dataclass(frozen=True)
class Strategy:
    kind: str  # agreed | majority | prefer
    name: str | None = None

    def __str__(self) -> str:
        return f"prefer={self.name}" if self.kind == "prefer" else self.kind


def parse_strategy(text: str, names: Sequence[str] | None = None) -> Strategy:
    kind, sep, name = text.partition("=")
    if text in ("agreed", "majority"):
        return Strategy(text)
    if kind == "prefer" and sep and name:
        if names is not None and name not in names:
            raise TageError(f"--strategy {text}: {name!r} is not one of the corpora ({', '.join(names)})",
                            fix="name a corpus as `tage merge` names it (its assignment's annotator or folder name), "
                                "or set the names with --names")
        return Strategy("prefer", name)
    raise TageError(f"unknown --strategy {text!r}", fix=f"use one of {', '.join(STRATEGIES)}")


@dataclass
class MergeSummary:
    instructions: int = 0
    agreed: int = 0  # two or more copies, all equal
    needs_review: int = 0  # copies disagree
    single: int = 0  # one copy worked on
    unannotated: int = 0  # nobody worked on it
    fallback: int = 0  # disagreements whose proposal is one copy because nothing was agreed
    text_differs: int = 0
    names: list[str] = field(default_factory=list)
    strategy: str = "agreed"

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


# -- the element-wise merge ----------------------------------------------------------------------------------

def _merged(lists: Sequence[Sequence], keep: Callable[[int], bool], child: Callable | None = None) -> tuple:
    """The elements (tasks, arguments or modifiers: anything with span and type) that ``keep`` accepts by the
    number of copies having them. The k-th element of one (span, type) in a copy matches the k-th in another,
    so a repeated element is neither merged away nor doubled. Order: the first copy's, then what others add."""
    copies: dict[tuple, list] = {}
    for elements in lists:
        seen: Counter = Counter()
        for e in elements:
            base = (e.span, e.type)
            copies.setdefault((base, seen[base]), []).append(e)
            seen[base] += 1
    return tuple(child(found[0], found) if child else found[0] for found in copies.values() if keep(len(found)))


def merge_tasks(versions: Sequence[Sequence[Task]], keep: Callable[[int], bool]) -> tuple[Task, ...]:
    def arguments(first: Task, found: list[Task]) -> Task:
        def modifiers(a_first, a_found):
            return dataclasses.replace(a_first, modifiers=_merged([a.modifiers for a in a_found], keep))

        return dataclasses.replace(first, arguments=_merged([t.arguments for t in found], keep, modifiers))

    return _merged(versions, keep, arguments)


def merge_grounding(versions: Sequence[Instruction], keep: Callable[[int], bool]) -> tuple[GroundingLayer, ...]:
    """Per vocabulary: the layer when ``keep`` accepts the number of copies having it, with the chunks
    ``keep`` accepts (chunks of one copy never overlap, and kept chunks are shared by a majority at least, so
    they never overlap either)."""
    n = len(versions[0].tokens)
    layers: dict[str, list[GroundingLayer]] = {}
    for ins in versions:
        for g in ins.grounding:
            layers.setdefault(g.vocabulary, []).append(g)
    out = []
    for vocabulary, found in layers.items():
        if not keep(len(found)):
            continue
        counted = Counter(c for g in found for c in dict.fromkeys(chunks(g.tags)))
        tags, _ = tags_from_chunks(n, [(c.span, c.label) for c, k in counted.items() if keep(k)])
        out.append(GroundingLayer(vocabulary=vocabulary, tags=tags))
    return tuple(out)


def same_annotation(a: Instruction, b: Instruction) -> bool:
    """Whether two copies of an instruction hold the same annotation (what a merge compares)."""
    return _content(a) == _content(b)


def _content(ins: Instruction) -> tuple:
    """What two copies must share to agree, order-blind: the task tree and each layer's chunks."""
    def key(e) -> tuple:
        return e.span.start, e.span.end, e.type

    tasks = sorted((key(t), sorted((key(a), sorted(map(key, a.modifiers))) for a in t.arguments)) for t in ins.tasks)
    layers = sorted((g.vocabulary, tuple(chunks(g.tags))) for g in ins.grounding if chunks(g.tags))
    return ins.tokens, tasks, layers


def _status(copies: Sequence[Instruction]) -> Status:
    statuses = {c.status for c in copies}
    for s in (Status.needs_review, Status.in_progress):
        if s in statuses:
            return s
    return Status.done


def _alternative(name: str, ins: Instruction, base: Instruction) -> dict:
    fields = set(_ALTERNATIVE_FIELDS) | ({"text", "tokens"} if ins.tokens != base.tokens else set())
    return {"name": name, **ins.model_dump(mode="json", include=fields, exclude_defaults=True)}


def _with_record(ins: Instruction, record: dict, fallback_corpus: str) -> Instruction:
    prov = ins.provenance or Provenance(corpus=fallback_corpus)
    extra = dict(prov.extra)
    if MERGE_KEY in extra:  # merging merged corpora: the earlier record stays, nested
        record = {**record, "previous": extra[MERGE_KEY]}
    extra[MERGE_KEY] = record
    return ins.model_copy(update={"provenance": prov.model_copy(update={"extra": extra})})


def merge_instruction(copies: Sequence[tuple[str, Instruction]], strategy: Strategy, corpus: str = "merged",
                      ) -> tuple[Instruction, str]:
    """Merge one instruction's copies (name, instruction) — every copy, worked on or not. Returns the merged
    instruction and what happened: ``unannotated``, ``single``, ``agreed`` or ``needs_review`` (with
    ``+fallback`` and ``+text`` when those apply)."""
    worked = [(n, c) for n, c in copies if is_annotated(c)]
    if not worked:
        return copies[0][1], "unannotated"
    names = [n for n, _ in worked]
    base = worked[0][1]
    record: dict = {"format": FORMAT, "strategy": str(strategy), "annotators": names}
    if len(worked) == 1:
        return _with_record(base, record, corpus), "single"
    versions = [c for _, c in worked]
    notes = tuple(dict.fromkeys(note for c in versions for note in c.notes))
    stamps = [c.updated_at for c in versions if c.updated_at is not None]
    common = {"annotator": ",".join(names), "notes": notes, "updated_at": max(stamps, key=datetime.timestamp) if stamps else None}
    contents = [_content(c) for c in versions]
    if all(x == contents[0] for x in contents[1:]):
        return _with_record(base.model_copy(update={**common, "status": _status(versions)}), record, corpus), "agreed"

    outcome = "needs_review"
    n = len(versions)
    chosen = dict(worked).get(strategy.name) if strategy.kind == "prefer" else None
    text_differs = any(c.tokens != base.tokens for c in versions)
    if text_differs:  # spans of different texts cannot be merged element by element
        pick = chosen or base
        proposal = (pick.tasks, pick.grounding, f"version of {names[versions.index(pick)]} (the texts differ)")
        base, outcome = pick, outcome + "+text"
    elif chosen is not None:
        proposal = (chosen.tasks, chosen.grounding, f"version of {strategy.name}")
    else:
        keep = (lambda k: k == n) if strategy.kind == "agreed" else (lambda k: 2 * k > n)
        proposal = (merge_tasks([c.tasks for c in versions], keep), merge_grounding(versions, keep),
                    "agreed elements" if strategy.kind == "agreed" else "majority elements")
    tasks, grounding, how = proposal
    if not tasks and any(c.tasks for c in versions):
        order = ([chosen] if chosen is not None else []) + versions
        pick = next(c for c in order if c.tasks)
        tasks, grounding = pick.tasks, pick.grounding
        how = f"version of {names[versions.index(pick)]} (nothing agreed)"
        outcome += "+fallback"
    record["proposal"] = how
    record["alternatives"] = [_alternative(name, c, base) for name, c in worked]
    note = f"merge: the versions of {', '.join(names)} differ; the alternatives are in provenance.extra.{MERGE_KEY}"
    merged = base.model_copy(update={**common, "notes": (*notes, note), "tasks": tasks, "grounding": grounding,
                                     "status": Status.needs_review})
    return _with_record(merged, record, corpus), outcome


def merge_corpora(paths: Sequence[Path | str], output: Path | str, strategy: str = "agreed",
                  names: Sequence[str] = (), name: str | None = None) -> MergeSummary:
    """Merge the corpora at ``paths`` into a corpus folder at ``output`` (written atomically)."""
    paths, output = [Path(p) for p in paths], Path(output)
    if len(paths) < 2:
        raise TageError("merging needs at least two corpora", fix="tage merge ana/ ben/ -o merged")
    check_output(output, CORPUS_OUTPUT, paths)  # not one of the inputs, nor holding one: before any work
    names = corpus_names(paths, names)
    parsed = parse_strategy(strategy, names)
    corpora = [index_corpus(p, lambda rec: rec.instruction) for p in paths]
    first_manifest = load_manifest_or_none(paths[0])
    corpus = first_manifest.name if first_manifest else paths[0].stem
    summary = MergeSummary(names=names, strategy=str(parsed))
    out: list[Instruction] = []
    for ident in dict.fromkeys(ident for c in corpora for ident in c):
        ins, outcome = merge_instruction([(n, c[ident]) for n, c in zip(names, corpora) if ident in c], parsed, corpus)
        kind = outcome.split("+")[0]
        setattr(summary, kind, getattr(summary, kind) + 1)
        summary.fallback += "+fallback" in outcome
        summary.text_differs += "+text" in outcome
        out.append(ins)
    summary.instructions = len(out)
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / REPORT_FILE
        report.write_text(json.dumps({"format": FORMAT, "corpora": [{"name": n, "path": str(p)} for n, p in zip(names, paths)],
                                      **summary.as_dict()}, indent=2) + "\n", encoding="utf-8")
        write_corpus(output, out, name=name or output.name, extra_files=[report], inputs=paths,
                     description=f"merged from {', '.join(names)} (strategy {parsed}); see {REPORT_FILE}")
    return summary


# -- for an adjudication screen --------------------------------------------------------------------------------

@dataclass(frozen=True)
class Alternative:
    name: str
    instruction: Instruction


def merge_record(ins: Instruction) -> dict | None:
    return (ins.provenance.extra.get(MERGE_KEY) if ins.provenance else None) or None


def alternatives_of(ins: Instruction) -> list[Alternative]:
    """Every copy a merge kept for this instruction, as a whole instruction each (empty when they agreed)."""
    record = merge_record(ins) or {}
    out = []
    base = ins.model_dump(mode="json", exclude={"provenance", *_ALTERNATIVE_FIELDS})
    for alt in record.get("alternatives", ()):
        fields = {k: v for k, v in alt.items() if k != "name"}
        # the record is JSON (updated_at an ISO string, which the strict Instruction takes only from JSON)
        copy = Instruction.model_validate_json(json.dumps({**base, **fields}))
        out.append(Alternative(alt["name"], copy.model_copy(update={"provenance": ins.provenance})))
    return out


def support(alternatives: Sequence[Alternative], vocabulary: str = DEFAULT_VOCABULARY) -> dict[str, dict[Item, list[str]]]:
    """Per tier (:data:`~tage_data.agreement.elements.TIERS`), every item any copy has, with the names of the
    copies that have it: an item not held by all is a difference to show side by side."""
    vocab = find_vocabulary(vocabulary)
    unknown = vocab.unknown if vocab else "unk"
    out: dict[str, dict[Item, list[str]]] = {t: {} for t in TIERS}
    for alt in alternatives:
        ins = alt.instruction
        for tier, items in zip(TIERS, tier_items(ins.tasks, ins.layer(vocabulary), unknown)):
            for item in dict.fromkeys(items):
                out[tier].setdefault(item, []).append(alt.name)
    return out


def take_version(ins: Instruction, name: str) -> Instruction:
    """The instruction resolved to the copy of ``name``: its layers, status ``done``, and ``kept: name`` in the
    merge record (the alternatives stay, so the decision can be revisited)."""
    chosen = next((a.instruction for a in alternatives_of(ins) if a.name == name), None)
    if chosen is None:
        raise TageError(f"{ins.id}: no version of {name!r} was kept by the merge",
                        fix=f"choose one of: {', '.join(a.name for a in alternatives_of(ins)) or '(none)'}")
    record = {**merge_record(ins), "kept": name}
    extra = {**ins.provenance.extra, MERGE_KEY: record}
    return ins.model_copy(update={"tasks": chosen.tasks, "grounding": chosen.grounding, "text": chosen.text,
                                  "tokens": chosen.tokens, "status": Status.done,
                                  "provenance": ins.provenance.model_copy(update={"extra": extra})})


__all__ = ["Alternative", "MERGE_KEY", "MergeSummary", "Strategy", "alternatives_of", "merge_corpora", "same_annotation",
           "merge_grounding", "merge_instruction", "merge_record", "merge_tasks", "parse_strategy", "support",
           "take_version"]

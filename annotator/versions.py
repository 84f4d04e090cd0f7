"""Each annotator's version of a disputed instruction, side by side: what adjudication shows, takes and records.

``tage merge`` keeps every copy of an instruction the annotators disagree on (``tage_data.agreement.merge``:
:func:`alternatives_of`, :func:`support`, :func:`take_version`). Here those versions become **differences**:
rows of elements that not every version has, each row with every version's *side* of it:

========== ================================================ =========================================
tier       a row is                                         under
========== ================================================ =========================================
task       tasks (each with its arguments)                  the instruction
argument   arguments (each with its modifiers)              a task every version has
modifier   modifiers                                        an argument (of such a task) every version has
grounding  chunks                                           a grounding layer
========== ================================================ =========================================

What every version has is no row: the task tree shows it once. Counterparts share a row: the elements under one
parent whose spans overlap (Theme 2-3 in one version, Theme 3-3 in another; Motion 0-0 and Bringing 0-0), so a
row reads as "this is where they differ". Rows come from the versions only, so they stay put while the
adjudicator edits; :func:`holders` says which versions the instruction agrees with on a row *now*.

Taking a version of a row (``annotator.edits.take_difference``) replaces what the instruction has on the row
with that version's side. After every edit of a disputed instruction :func:`recorded` writes down, in the merge
record, whose version each row now holds (``decisions``), whose version the whole instruction is (``kept``,
as ``take_version`` writes it) or that it is nobody's (``edited``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

# same_annotation: the merge's own test of "these copies agree" (order-blind task tree and chunks)
from tage_data.agreement.merge import MERGE_KEY, Alternative, alternatives_of, merge_record, same_annotation, support
from tage_data.grounding import Chunk, chunks
from tage_data.model import Argument, Instruction, Modifier, Task

TIERS = ("task", "argument", "modifier", "grounding")
Key = tuple[int, int, str]  # (start, end, type) of an element, (start, end, class) of a chunk
Element = Task | Argument | Modifier | Chunk


def key(e: Element) -> Key:
    if isinstance(e, Chunk):
        return e.start, e.end, e.label
    return e.span.start, e.span.end, e.type


def _full(e: Element) -> tuple:
    """An element with everything under it, order-blind: two sides are the same when these are."""
    if isinstance(e, Task):
        return key(e), tuple(sorted(_full(a) for a in e.arguments))
    if isinstance(e, Argument):
        return key(e), tuple(sorted(key(m) for m in e.modifiers))
    return key(e), ()


@dataclass(frozen=True)
class Difference:
    tier: str  # one of TIERS
    parent: tuple  # task: (); argument: (task key,); modifier: (task key, argument key); grounding: (vocabulary,)
    where: str  # the parent, readable ("Placing 0-0 'put'"; the layer for grounding; "" for tasks)
    span: tuple[int, int]  # the row's extent: every side's elements lie in it
    sides: dict[str, tuple[Element, ...]] = field(compare=False)  # version name -> its elements on the row
    agreed: frozenset[Key] = field(compare=False, default=frozenset())  # under the parent, in every version
    tokens: tuple[str, ...] = field(compare=False, default=())


def has_versions(ins: Instruction | None) -> bool:
    record = merge_record(ins) if ins is not None else None
    return bool(record and record.get("alternatives"))


def _with_record(ins: Instruction, record: dict) -> Instruction:
    prov = ins.provenance
    return ins.model_copy(update={"provenance": prov.model_copy(update={"extra": {**prov.extra, MERGE_KEY: record}})})


def versions_of(ins: Instruction) -> list[Alternative]:
    """Every annotator's version of ``ins`` kept by the merge, as whole instructions ([] when none)."""
    return alternatives_of(ins) if has_versions(ins) else []


def phrase(tokens: Sequence[str], start: int, end: int) -> str:
    return " ".join(tokens[start:end + 1])


def describe(e: Element, tokens: Sequence[str]) -> str:
    """``Theme 2-3 'red mug' [isColour 2-2 'red']``: a task lists its arguments, an argument its modifiers."""
    start, end, label = key(e)
    text = f"{label} {start}-{end} {phrase(tokens, start, end)!r}"
    below = e.arguments if isinstance(e, Task) else e.modifiers if isinstance(e, Argument) else ()
    if below:
        text += " [" + ", ".join(describe(b, tokens) for b in below) + "]"
    return text


def describe_side(row: Difference, name: str) -> str:
    side = row.sides.get(name, ())
    return " · ".join(describe(e, row.tokens) for e in side) if side else "–"


# --- the rows ----------------------------------------------------------------------------------------------

def _parent_of(labels: tuple[str, ...], spans: tuple[tuple[int, int], ...]) -> tuple[tuple, Key]:
    """A support item (``tage_data.agreement.elements``) as (parent, key of the element itself)."""
    keys = [(s[0], s[1], t) for s, t in zip(spans, labels)]
    return tuple(keys[:-1]), keys[-1]


def children(ins: Instruction, tier: str, parent: tuple) -> list[Element] | None:
    """The elements of ``tier`` under ``parent`` in ``ins`` (None when the parent is not there)."""
    if tier == "grounding":
        layer = ins.layer(parent[0])
        return chunks(layer.tags) if layer is not None else []
    if tier == "task":
        return list(ins.tasks)
    task = next((t for t in ins.tasks if key(t) == parent[0]), None)
    if task is None:
        return None
    if tier == "argument":
        return list(task.arguments)
    arg = next((a for a in task.arguments if key(a) == parent[1]), None)
    return None if arg is None else list(arg.modifiers)


def _where(tier: str, parent: tuple, tokens: Sequence[str]) -> str:
    if tier == "grounding":
        return parent[0]
    return " → ".join(f"{t} {s}-{e} {phrase(tokens, s, e)!r}" for s, e, t in parent)


def _group(keys: list[Key]) -> list[tuple[list[Key], tuple[int, int]]]:
    """Keys whose spans overlap share a row (sorted by start, a key can only join the last row)."""
    rows: list[tuple[list[Key], tuple[int, int]]] = []
    for k in sorted(keys):
        if rows and k[0] <= rows[-1][1][1]:
            members, (s, e) = rows[-1]
            rows[-1] = ([*members, k], (s, max(e, k[1])))
        else:
            rows.append(([k], (k[0], k[1])))
    return rows


def differences(alternatives: Sequence[Alternative]) -> list[Difference]:
    """The rows where the versions differ (see the module docstring), in :data:`TIERS` order. None when the
    versions' texts differ: their spans cannot be set side by side (only a whole version can be taken)."""
    if len(alternatives) < 2:
        return []
    tokens = alternatives[0].instruction.tokens
    if any(a.instruction.tokens != tokens for a in alternatives):
        return []
    n = len(alternatives)
    held: dict[tuple[str, tuple], dict[Key, list[str]]] = {}
    for tier, items in support(alternatives).items():
        if tier == "grounded":
            continue  # an argument's class: shown as the grounding chunks themselves
        for (labels, spans), names in items.items():
            parent, k = _parent_of(labels, spans)
            held.setdefault((tier, parent), {})[k] = names
    for alt in alternatives:  # chunks, per layer (a layer a version lacks has no chunk there)
        for g in alt.instruction.grounding:
            for c in dict.fromkeys(chunks(g.tags)):
                held.setdefault(("grounding", (g.vocabulary,)), {}).setdefault(key(c), []).append(alt.name)

    def agreed(tier: str, parent: tuple) -> frozenset[Key]:
        return frozenset(k for k, names in held.get((tier, parent), {}).items() if len(names) == n)

    def parent_agreed(tier: str, parent: tuple) -> bool:
        # argument rows only under a task every version has; modifier rows under such a task's agreed argument
        if tier == "argument":
            return parent[0] in agreed("task", ())
        if tier == "modifier":
            return parent[0] in agreed("task", ()) and parent[1] in agreed("argument", parent[:1])
        return True

    out = []
    for (tier, parent), names_of in sorted(held.items(), key=lambda kv: (TIERS.index(kv[0][0]), kv[0][1])):
        if not parent_agreed(tier, parent):
            continue
        same = agreed(tier, parent)
        for members, span in _group([k for k in names_of if k not in same]):
            wanted = set(members)
            sides = {a.name: tuple(e for e in children(a.instruction, tier, parent) or () if key(e) in wanted)
                     for a in alternatives}
            out.append(Difference(tier, parent, _where(tier, parent, tokens), span, sides, same, tokens))
    return out


# --- the instruction against the rows ------------------------------------------------------------------------

def on_row(row: Difference, e: Element) -> bool:
    """Is ``e`` (an element under the row's parent) on the row: overlapping it, and not one every version has?"""
    s, t, _ = k = key(e)
    return k not in row.agreed and s <= row.span[1] and row.span[0] <= t


def holders(row: Difference, ins: Instruction) -> list[str]:
    """The versions whose side of ``row`` the instruction has now ([] when none: edited, or not decided)."""
    found = children(ins, row.tier, row.parent)
    if found is None:
        return []
    mine = sorted(_full(e) for e in found if on_row(row, e))
    return [name for name, side in row.sides.items() if sorted(_full(e) for e in side) == mine]


def marks(alternatives: Sequence[Alternative]) -> dict[tuple[Key, ...], list[str]]:
    """For the task tree: (task key[, argument key[, modifier key]]) -> the versions that have that element,
    for every element some version has (an element of the tree found here with every name needs no mark, one
    not found is nobody's: the adjudicator's own)."""
    out: dict[tuple[Key, ...], list[str]] = {}
    for tier, items in support(alternatives).items():
        if tier != "grounded":
            for (labels, spans), names in items.items():
                out[tuple((s[0], s[1], t) for s, t in zip(spans, labels))] = names
    return out


def recorded(ins: Instruction) -> Instruction:
    """``ins`` with its merge record saying whose version each row and the whole instruction now hold:
    ``decisions`` (per row: tier, where, every side, ``kept``: the names), ``kept`` (the version the instruction
    equals, as ``take_version`` writes it; absent when it equals none) and ``edited`` (it equals none)."""
    if not has_versions(ins):
        return ins
    record = merge_record(ins)
    alternatives = versions_of(ins)
    decisions = [{"tier": r.tier, "where": r.where, "sides": {n: describe_side(r, n) for n in r.sides},
                  "kept": holders(r, ins)} for r in differences(alternatives)]
    equal = [a.name for a in alternatives if same_annotation(ins, a.instruction)]
    new = {**record, "decisions": decisions, "edited": not equal}
    if equal:
        new["kept"] = record["kept"] if record.get("kept") in equal else equal[0]
    else:
        new.pop("kept", None)
    return ins if new == record else _with_record(ins, new)

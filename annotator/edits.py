"""Pure edits of one instruction: each takes an :class:`Instruction` and returns a new one.

The state layer journals and applies what these return; keeping them pure makes every edit easy to test
and to undo (the old instruction *is* the undo record).

Elements of the task tree are addressed by paths: ``(task,)``, ``(task, argument)`` or
``(task, argument, modifier)``, all 0-based.
"""

from __future__ import annotations

from tage_data.agreement import merge
from tage_data.grounding import chunks
from tage_data.model import Argument, GroundingLayer, Instruction, Modifier, Span, Task

from . import versions

Path = tuple[int, ...]


def elements(ins: Instruction) -> list[Path]:
    """Every element of the task tree in display order."""
    out: list[Path] = []
    for ti, t in enumerate(ins.tasks):
        out.append((ti,))
        for ai, a in enumerate(t.arguments):
            out.append((ti, ai))
            out += [(ti, ai, mi) for mi in range(len(a.modifiers))]
    return out


def element(ins: Instruction, path: Path) -> Task | Argument | Modifier:
    t = ins.tasks[path[0]]
    if len(path) == 1:
        return t
    a = t.arguments[path[1]]
    return a if len(path) == 2 else a.modifiers[path[2]]


def _replace(seq: tuple, i: int, new) -> tuple:
    return (*seq[:i], new, *seq[i + 1:])


def _with_task(ins: Instruction, ti: int, task: Task | None) -> Instruction:
    tasks = ins.tasks[:ti] + ins.tasks[ti + 1:] if task is None else _replace(ins.tasks, ti, task)
    return ins.model_copy(update={"tasks": tasks})


def add_task(ins: Instruction, span: Span, type_: str) -> tuple[Instruction, Path]:
    """A new task after the last task that starts at or before ``span`` (tasks stay in sentence order)."""
    pos = sum(1 for t in ins.tasks if t.span.start <= span.start)
    tasks = (*ins.tasks[:pos], Task(span=span, type=type_), *ins.tasks[pos:])
    return ins.model_copy(update={"tasks": tasks}), (pos,)


def add_argument(ins: Instruction, ti: int, span: Span, type_: str) -> tuple[Instruction, Path]:
    t = ins.tasks[ti]
    t = t.model_copy(update={"arguments": (*t.arguments, Argument(span=span, type=type_))})
    return _with_task(ins, ti, t), (ti, len(t.arguments) - 1)


def add_modifier(ins: Instruction, ti: int, ai: int, span: Span, type_: str) -> tuple[Instruction, Path]:
    t = ins.tasks[ti]
    a = t.arguments[ai]
    a = a.model_copy(update={"modifiers": (*a.modifiers, Modifier(span=span, type=type_))})
    t = t.model_copy(update={"arguments": _replace(t.arguments, ai, a)})
    return _with_task(ins, ti, t), (ti, ai, len(a.modifiers) - 1)


def _update(ins: Instruction, path: Path, **changes) -> Instruction:
    t = ins.tasks[path[0]]
    if len(path) == 1:
        return _with_task(ins, path[0], t.model_copy(update=changes))
    a = t.arguments[path[1]]
    if len(path) == 2:
        a = a.model_copy(update=changes)
    else:
        a = a.model_copy(update={"modifiers": _replace(a.modifiers, path[2], a.modifiers[path[2]].model_copy(update=changes))})
    return _with_task(ins, path[0], t.model_copy(update={"arguments": _replace(t.arguments, path[1], a)}))


def retype(ins: Instruction, path: Path, type_: str) -> Instruction:
    return _update(ins, path, type=type_)


def respan(ins: Instruction, path: Path, span: Span) -> Instruction:
    return _update(ins, path, span=span)


def delete(ins: Instruction, path: Path) -> Instruction:
    t = ins.tasks[path[0]]
    if len(path) == 1:
        return _with_task(ins, path[0], None)
    if len(path) == 2:
        args = t.arguments[:path[1]] + t.arguments[path[1] + 1:]
        return _with_task(ins, path[0], t.model_copy(update={"arguments": args}))
    a = t.arguments[path[1]]
    a = a.model_copy(update={"modifiers": a.modifiers[:path[2]] + a.modifiers[path[2] + 1:]})
    return _with_task(ins, path[0], t.model_copy(update={"arguments": _replace(t.arguments, path[1], a)}))


def move_task(ins: Instruction, ti: int, delta: int) -> tuple[Instruction, int]:
    """Swap task ``ti`` with its neighbour; returns the task's new index (unchanged at either end)."""
    tj = ti + delta
    if not 0 <= tj < len(ins.tasks):
        return ins, ti
    tasks = list(ins.tasks)
    tasks[ti], tasks[tj] = tasks[tj], tasks[ti]
    return ins.model_copy(update={"tasks": tuple(tasks)}), tj


# --- grounding layers -------------------------------------------------------------------------------------

def _layer_tags(ins: Instruction, vocabulary: str) -> list[str]:
    layer = ins.layer(vocabulary)
    return list(layer.tags) if layer is not None and len(layer.tags) == len(ins.tokens) else ["O"] * len(ins.tokens)


def _with_layer(ins: Instruction, vocabulary: str, tags: list[str]) -> Instruction:
    new = GroundingLayer(vocabulary=vocabulary, tags=tuple(tags))
    layers = list(ins.grounding)
    for i, g in enumerate(layers):
        if g.vocabulary == vocabulary:
            layers[i] = new
            break
    else:
        layers.append(new)
    return ins.model_copy(update={"grounding": tuple(layers)})


def _repair_after(tags: list[str], end: int) -> None:
    """A chunk cut by an edit ending at ``end`` restarts with B- at ``end + 1`` (BIO stays valid)."""
    nxt = end + 1
    if nxt < len(tags) and tags[nxt].startswith("I-"):
        tags[nxt] = "B-" + tags[nxt][2:]


def ground(ins: Instruction, vocabulary: str, span: Span, label: str) -> Instruction:
    """Tag ``span`` as one chunk of ``label`` (B- then I-); chunks it cuts into stay valid BIO."""
    tags = _layer_tags(ins, vocabulary)
    for i in range(span.start, span.end + 1):
        tags[i] = ("B-" if i == span.start else "I-") + label
    _repair_after(tags, span.end)
    return _with_layer(ins, vocabulary, tags)


def unground(ins: Instruction, vocabulary: str, token: int) -> Instruction | None:
    """Remove the chunk covering ``token`` (None when the token is not in a chunk)."""
    layer = ins.layer(vocabulary)
    if layer is None:
        return None
    for c in chunks(layer.tags):
        if c.start <= token <= c.end:
            tags = list(layer.tags)
            for i in range(c.start, c.end + 1):
                tags[i] = "O"
            return _with_layer(ins, layer.vocabulary, tags)
    return None


# --- adjudication: taking an annotator's version (annotator.versions) --------------------------------------

def take_version(ins: Instruction, name: str) -> Instruction:
    """The whole version of ``name`` (its layers, status done, ``kept: name`` in the merge record): the
    merge's own ``take_version``; a TageError when the merge kept no version of that name."""
    return merge.take_version(ins, name)


def take_difference(ins: Instruction, row: versions.Difference, name: str) -> Instruction:
    """What ``ins`` has on ``row`` replaced by ``name``'s side of it (nothing, when that version has nothing
    there). A LookupError when the row's parent (a task or argument every version has) is no longer in ``ins``."""
    side = row.sides[name]
    if row.tier == "grounding":
        vocabulary = row.parent[0]
        tags = _layer_tags(ins, vocabulary)
        for c in chunks(tags):
            if versions.on_row(row, c):
                tags[c.start:c.end + 1] = ["O"] * (c.end - c.start + 1)
        for c in side:
            tags[c.start:c.end + 1] = [f"B-{c.label}", *[f"I-{c.label}"] * (c.end - c.start)]
            _repair_after(tags, c.end)
        return _with_layer(ins, vocabulary, tags)
    path = _parent_path(ins, row)
    if path is None:
        raise LookupError(f"{row.where} is no longer in the instruction")
    found = versions.children(ins, row.tier, row.parent)
    on = [k for k, e in enumerate(found) if versions.on_row(row, e)]
    keep = [e for k, e in enumerate(found) if k not in on]
    # where the replaced elements were; else in sentence order
    at = on[0] if on else sum(1 for e in keep if e.span.start <= row.span[0])
    new = (*keep[:at], *side, *keep[at:])
    if not path:
        return ins.model_copy(update={"tasks": new})
    return _update(ins, path, **({"arguments": new} if len(path) == 1 else {"modifiers": new}))


def _parent_path(ins: Instruction, row: versions.Difference) -> Path | None:
    """The tree path of the row's parent in ``ins``: () for tasks, (task,) for arguments, (task, argument)."""
    path: Path = ()
    below: tuple = ins.tasks
    for k in row.parent:
        i = next((i for i, e in enumerate(below) if versions.key(e) == k), None)
        if i is None:
            return None
        path += (i,)
        below = getattr(below[i], "arguments", ())
    return path

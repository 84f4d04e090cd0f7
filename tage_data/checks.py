"""Rules over one instruction of the data model (any source format).

:func:`check_instruction` returns findings without file and line; the caller knows those.
:func:`canonicalize_types` applies the type repairs that the findings mark as repairable.
"""

from __future__ import annotations

import re
from collections.abc import Callable

from .findings import Finding
from .grounding import bio_problems
from .inventory import Inventory, Vocabulary, find_vocabulary
from .model import Argument, Instruction, Modifier, Task
from .suggestions import check_suggestions


# Control characters (Unicode category Cc) other than tab and line ends: invisible, they end C strings (NUL),
# move terminal cursors and break CSV readers, and no instruction needs one.
_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f]")


def control_character_finding(text: str) -> Finding | None:
    """TG604 for the first control character in ``text``, or None."""
    m = None if text.isprintable() else _CONTROL.search(text)  # isprintable: a fast no for almost every text
    if m is None:
        return None
    code = ord(m.group())
    name = " (NUL)" if code == 0 else ""
    return Finding("", 0, "TG604", f"the text holds the control character U+{code:04X}{name} at character {m.start() + 1}",
                   text=repr(text[max(0, m.start() - 20): m.end() + 20]), fix="delete it (or write the character meant)")


def _near_duplicate(name: str, known: tuple[str, ...]) -> str | None:
    """A canonical modifier name that ``name`` is a spelling variant of (isColor ~ isColour)."""
    low = name.lower().replace("-", "_")
    for k in known:
        kl = k.lower()
        if low == kl:
            return k
        if low.replace("_", "") == kl.replace("_", ""):
            return k
        # British/American spelling and one-letter slips
        if low.replace("our", "or") == kl.replace("our", "or"):
            return k
    return None


def type_finding(name: str, kind: str, inv: Inventory) -> Finding | None:
    """A finding for a task/argument/modifier type that is not in its inventory, or None."""
    if name in (inv.argument_set if kind == "argument" else inv.task_set if kind == "task" else inv.modifier_set):
        return None
    if kind == "modifier":
        variant = inv.modifier_variants.get(name) or _near_duplicate(name, inv.modifier_types)
        if variant and variant.lower() != name.lower():
            return Finding("", 0, "TG204", f"modifier type {name!r} is a variant of {variant!r}", text=name,
                           fix=f"write {variant!r}", repairable=True)
    canonical = inv.canonical_type(name, kind)
    if canonical:
        return Finding("", 0, "TG202", f"{kind} type {name!r} is mis-cased", text=name,
                       fix=f"write {canonical!r}", repairable=True)
    for other, names in (("task", inv.task_set), ("argument", inv.argument_set), ("modifier", inv.modifier_set)):
        if other != kind and (name in names or name.lower() in {n.lower() for n in names}):
            return Finding("", 0, "TG203", f"{other} type {name!r} used as a {kind} type", text=name,
                           fix=f"a {kind} needs one of the {kind} types (tage inventory --kind {kind})")
    return Finding("", 0, "TG201", f"unknown {kind} type {name!r}", text=name,
                   fix=f"use a {kind} type from schemas/inventory (tage inventory --kind {kind})")


def _canonical(name: str, kind: str, inv: Inventory) -> str:
    f = type_finding(name, kind, inv)
    if f is None or not f.repairable:
        return name
    if kind == "modifier":
        return inv.modifier_variants.get(name) or _near_duplicate(name, inv.modifier_types) or name
    return inv.canonical_type(name, kind) or name


def canonicalize_types(tasks: tuple[Task, ...], inv: Inventory) -> tuple[Task, ...]:
    """Repair mis-cased types and modifier variants; anything else is left as it is."""
    return tuple(
        Task(span=t.span, type=_canonical(t.type, "task", inv), arguments=tuple(
            Argument(span=a.span, type=_canonical(a.type, "argument", inv), modifiers=tuple(
                Modifier(span=m.span, type=_canonical(m.type, "modifier", inv)) for m in a.modifiers))
            for a in t.arguments))
        for t in tasks
    )


def check_instruction(ins: Instruction, inv: Inventory, vocab_loader: Callable[[str], Vocabulary | None] = find_vocabulary,
                      check_text: bool = True) -> list[Finding]:
    out: list[Finding] = []
    tokens = ins.tokens
    n = len(tokens)
    if check_text and tuple(ins.text.split()) != tokens:
        out.append(Finding("", 0, "TG601", "tokens are not the whitespace-split text", text=ins.text[:80],
                           fix="set tokens to text.split(), or fix the text"))
    control = control_character_finding(ins.text)
    if control is not None:
        out.append(control)
    # needs_review with a note is how an annotator says "unsure, and why" (the guidelines' `!`): valid untasked
    if not ins.tasks and (ins.status.value == "done" or (ins.status.value == "needs_review" and not ins.notes)):
        out.append(Finding("", 0, "TG603", f"instruction is marked {ins.status.value} but has no tasks",
                           fix="add its tasks, or mark it needs_review with a note saying why"))

    def out_of_range(span, what: str) -> None:
        out.append(Finding("", 0, "TG112", f"{what} span {span} is outside the {n} tokens (0..{n - 1})",
                           text=str(span), fix="spans are 0-based and inclusive"))

    def typed(f: Finding, where: str) -> None:
        f.message = f"{where}: {f.message}"
        out.append(f)

    tasks_, args_, mods_ = inv.task_set, inv.argument_set, inv.modifier_set
    seen_tasks: set = set()
    task_spans = [t.span for t in ins.tasks]
    # Labels ("task 2 (Placing), argument 1 (Theme)") are built only when a finding needs them: most
    # instructions are clean, and this loop is the validator's hot path.
    for ti, t in enumerate(ins.tasks):
        tlabel = lambda: f"task {ti + 1} ({t.type})"  # noqa: E731
        tspan = t.span
        if tspan.end >= n:
            out_of_range(tspan, tlabel())
        if t.type not in tasks_:
            typed(type_finding(t.type, "task", inv), tlabel())
        if not t.arguments:
            out.append(Finding("", 0, "TG301", f"{tlabel()} has no arguments", text=ins.phrase(tspan) if tspan.end < n else ""))
        key = (tspan.start, tspan.end, t.type)
        if key in seen_tasks:
            if t in ins.tasks[:ti]:
                out.append(Finding("", 0, "TG302", f"{tlabel()} repeats an earlier substructure exactly",
                                   fix="delete the repeated substructure"))
            else:
                out.append(Finding("", 0, "TG304", f"{tlabel()}: task span {tspan} with type {t.type} appears in an "
                                   "earlier substructure too",
                                   fix="fine when one verb governs two object sets; otherwise merge the substructures"))
        seen_tasks.add(key)
        seen_args: set = set()
        args = t.arguments
        for ai, a in enumerate(args):
            alabel = lambda: f"{tlabel()}, argument {ai + 1} ({a.type})"  # noqa: E731
            aspan = a.span
            in_range = aspan.end < n
            if not in_range:
                out_of_range(aspan, alabel())
            if a.type not in args_:
                typed(type_finding(a.type, "argument", inv), alabel())
            akey = (aspan.start, aspan.end, a.type)
            if akey in seen_args:
                out.append(Finding("", 0, "TG303", f"{alabel()} repeats an argument of the same task",
                                   fix="delete the repeated argument"))
            seen_args.add(akey)
            for bj in range(ai):
                b = args[bj].span
                if b.start <= aspan.end and aspan.start <= b.end and b != aspan:
                    out.append(Finding("", 0, "TG305", f"{alabel()} overlaps argument {bj + 1} ({args[bj].type}): {aspan} vs {b}",
                                       text=ins.phrase(aspan) if in_range else ""))
            if tspan.start <= aspan.end and aspan.start <= tspan.end:
                out.append(Finding("", 0, "TG306", f"{alabel()} overlaps its task's span {tspan}",
                                   text=ins.phrase(aspan) if in_range else ""))
            else:
                for tj, ts in enumerate(task_spans):
                    if tj != ti and ts.start <= aspan.end and aspan.start <= ts.end:
                        out.append(Finding("", 0, "TG307", f"{alabel()} overlaps the span {ts} of task {tj + 1}",
                                           text=ins.phrase(aspan) if in_range else ""))
                        break
            for m in a.modifiers:
                if m.span.end >= n:
                    out_of_range(m.span, f"{alabel()}, modifier {m.type}")
                if m.type not in mods_:
                    typed(type_finding(m.type, "modifier", inv), alabel())

    seen_vocab: set[str] = set()
    for layer in ins.grounding:
        if layer.vocabulary in seen_vocab:
            out.append(Finding("", 0, "TG406", f"two grounding layers for {layer.vocabulary}"))
        seen_vocab.add(layer.vocabulary)
        vocab = vocab_loader(layer.vocabulary)
        if vocab is None:
            out.append(Finding("", 0, "TG405", f"unknown detector vocabulary {layer.vocabulary!r}",
                               fix="add its file under schemas/vocabularies, or fix the name"))
        if len(layer.tags) != n:
            out.append(Finding("", 0, "TG404", f"grounding layer {layer.vocabulary} has {len(layer.tags)} tags for {n} tokens",
                               fix="one BIO tag per token"))
        for p in bio_problems(layer.tags, vocab.class_names if vocab else None):
            tok = tokens[p.index] if p.index < n else ""
            out.append(Finding("", 0, p.code, f"{layer.vocabulary}, token {p.index} ({tok!r}): {p.message}",
                               text=layer.tags[p.index]))
    if ins.suggestions is not None:
        out += check_suggestions(ins, inv, vocab_loader)
    return out


def unusual_argument_findings(ins: Instruction, inv: Inventory) -> list[Finding]:
    """TG205: argument types that the paper's table does not list for the task type (opt-in warnings)."""
    out = []
    for ti, t in enumerate(ins.tasks):
        usual = inv.usual_arguments.get(t.type)
        if not usual:
            continue
        for a in t.arguments:
            if a.type in inv.argument_set and a.type not in usual:
                out.append(Finding("", 0, "TG205", f"task {ti + 1} ({t.type}): argument type {a.type} is unusual "
                                   f"(usual: {', '.join(sorted(usual))})", text=a.type))
    return out

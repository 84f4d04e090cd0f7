"""The task layer as a tree (task → arguments → modifiers), the current element highlighted, and each
element's validation problems inline.

Each argument shows its grounding class under the current layer (``→ cup``, ``→ unk``); every element
that uses the same span as the current one is marked ``≡ shared`` (sharing, a second type); an argument that
reuses an earlier task's span where the later task's words hold a pronoun shows which (``"it" → 'book'``:
coreference points at the antecedent). The box scrolls to keep the current element in view.
"""

from __future__ import annotations

import re

from rich.text import Text
from textual.geometry import Region

from tage_data import suggestions as suggested
from tage_data.findings import Finding
from tage_data.grounding import grounding_of
from tage_data.model import Instruction, Span

from .. import edits
from ..state import AnnotatorState
from ..versions import key
from .state_view import StateView

_WHERE = re.compile(r"^task (\d+)(?: \([^)]*\))?(?:, argument (\d+))?")
PRONOUNS = frozenset("it them they its their there one ones this that these those him her he she".split())


def _locate(f: Finding) -> tuple[int, ...]:
    """The tree element a finding's message names ("task 2 (Placing), argument 1 ..."), else ()."""
    m = _WHERE.match(f.message)
    if not m:
        return ()
    return (int(m.group(1)) - 1,) if m.group(2) is None else (int(m.group(1)) - 1, int(m.group(2)) - 1)


def pronoun_for(ins: Instruction, ti: int, span: Span) -> int | None:
    """The pronoun token that argument ``span`` of task ``ti`` stands for, when the span is an earlier task's
    argument lying before this task and this task's words (up to the next task) hold a pronoun."""
    task = ins.tasks[ti]
    if span.end >= task.span.start:
        return None
    if not any(span == a.span for t in ins.tasks[:ti] for a in t.arguments):
        return None
    later = [t.span.start for t in ins.tasks if t.span.start > task.span.end]
    stop = min(later) if later else len(ins.tokens)
    for i in range(task.span.end + 1, stop):
        if ins.tokens[i].lower().strip(".,!?;:") in PRONOUNS:
            return i
    return None


class TaskTree(StateView):
    def __init__(self, state: AnnotatorState, **kw):
        super().__init__(state, **kw)
        self._lines = -1
        self.current_line: int | None = None

    def _changed(self, what: str) -> None:
        if what in ("message", "progress"):
            return
        st = self.state
        key = (st.current, None if st.current is None else st.store.version(st.current), st.element, st.vocabulary)
        if what == "cursor" and key == self._shown:
            return  # the token cursor moved: the tree is unchanged
        self._shown = key
        text = self.render_tree()
        lines = text.plain.count("\n") + 1
        # the tree fills its box (min-height 100%): its size changes, and needs a layout pass, only when
        # it is taller than the box before or after
        box = self.parent.size.height if self.parent is not None else 0
        self.update(text, layout=lines != self._lines and max(lines, self._lines) > box)
        self._lines = lines
        self.follow_current()  # right away when the height did not change; once laid out when it did
        self.call_after_refresh(self.follow_current)

    def follow_current(self) -> None:
        """Scroll the tree's box so that the current element is visible."""
        if self.current_line is None or self.parent is None:
            return
        self.parent.scroll_to_region(Region(0, self.current_line, 1, 1), animate=False, immediate=True)

    def render_tree(self) -> Text:
        st = self.state
        ins = st.instruction
        out = Text(no_wrap=True, overflow="ellipsis")  # one line per element: the scroll follows line numbers
        self.current_line = None
        if ins is None:
            return out
        refs = st.pending
        if not ins.tasks:
            out.append("no tasks yet: select the task words (shift+←/→, f) and press t", "dim")
            if refs:
                out.append("\n")
                self._suggestions(out, ins, refs, 0, 1)
            return out
        by_path: dict[tuple[int, ...], list[Finding]] = {}
        for f in st.findings(st.current):
            by_path.setdefault(_locate(f), []).append(f)
        current = st.element_path
        focus = edits.element(ins, current).span if current is not None else None
        layer = ins.layer(st.vocabulary)
        # adjudication: which versions have each element (what all have is unmarked; what none has is new)
        held = st.version_marks if st.versions else None
        for n, path in enumerate(edits.elements(ins)):
            el = edits.element(ins, path)
            depth = len(path) - 1
            line = Text(self._branch(ins, path))
            line.append(el.type, {0: "bold cyan", 1: "green", 2: "yellow"}[depth])
            line.append(f"  {el.span.start}-{el.span.end} ", "dim")
            if el.span.end < len(ins.tokens):
                line.append(repr(ins.phrase(el.span)))
            if depth == 1:
                line.append(f" → {grounding_of(layer, el.span)}", "magenta")
                p = pronoun_for(ins, path[0], el.span)
                if p is not None:
                    line.append(f"  ({ins.tokens[p]!r} {p} points here)", "dim italic")
            if focus is not None and path != current and el.span == focus:
                line.append("  ≡ shared", "bold blue")
            if held is not None:
                names = held.get(tuple(key(edits.element(ins, path[:k])) for k in range(1, len(path) + 1)))
                if names is None:
                    line.append("  ◆ new", "bold yellow")
                elif len(names) < len(st.versions):
                    line.append(f"  ◆ {','.join(names)}", "bold magenta")
            for f in by_path.get(path, ()):
                line.append(f"  {'✘' if f.severity == 'error' else '⚠'} {f.code}", "red" if f.severity == "error" else "yellow")
            if path == current:
                line.stylize("reverse")
                line = Text("▶ ").append_text(line)
                self.current_line = n
            else:
                line = Text("  ").append_text(line)
            out.append_text(line)
            out.append("\n")
        if refs:
            self._suggestions(out, ins, refs, len(edits.elements(ins)), len(edits.elements(ins)))
        return out

    def _suggestions(self, out: Text, ins: Instruction, refs: list, first_row: int, first_line: int) -> None:
        """The open suggestions below the tree, dim italic and marked ``?`` with their score: they are not
        annotations until accepted (y; A all; x rejects)."""
        st = self.state
        layer = ins.suggestions
        out.append(f"  suggested by {layer.model.name} ({layer.score:.2f}): y accept · A all · x reject\n", "dim")
        for k, ref in enumerate(refs):
            el = suggested.element(ins, ref)
            line = Text()
            if ref.chunk is not None:
                line.append("? ground ", "italic")
                line.append(f"{ins.phrase(el.span)!r} {el.span.start}-{el.span.end} → {el.label}", "italic magenta")
            elif ref.argument is None:
                line.append(f"? {el.type}", "italic cyan")
                line.append(f"  {el.span.start}-{el.span.end} {ins.phrase(el.span)!r}", "italic")
            else:
                task = layer.tasks[ref.task]
                line.append(f"  ? {el.type}", "italic green")
                line.append(f"  {el.span.start}-{el.span.end} {ins.phrase(el.span)!r} (of {task.type} "
                            f"{task.span.start}-{task.span.end})", "italic")
            line.append(f"  {el.score:.2f}", "bold red" if el.score < 0.6 else "dim")
            line.stylize("dim")
            if st.element == first_row + k:
                line.stylize("reverse")
                line = Text("▶ ").append_text(line)
                self.current_line = first_line + 1 + k
            else:
                line = Text("  ").append_text(line)
            out.append_text(line)
            out.append("\n")

    @staticmethod
    def _branch(ins: Instruction, path: edits.Path) -> str:
        """The tree's drawing: ├ for an argument with a sibling after it, └ for the last, │ beside modifiers."""
        task = ins.tasks[path[0]]
        if len(path) == 1:
            return f"{path[0] + 1}. "
        last_arg = path[1] == len(task.arguments) - 1
        if len(path) == 2:
            return "  " + ("└ " if last_arg else "├ ")
        mods = task.arguments[path[1]].modifiers
        return "  " + ("  " if last_arg else "│ ") + ("└ " if path[2] == len(mods) - 1 else "├ ")

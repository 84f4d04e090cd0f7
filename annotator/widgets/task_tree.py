"""The task layer as a tree (task → arguments → modifiers), the current element highlighted, and each
element's validation problems inline."""

from __future__ import annotations

import re

from rich.text import Text
from .state_view import StateView

from tage_data.findings import Finding

from .. import edits
from ..state import AnnotatorState

_WHERE = re.compile(r"^task (\d+)(?: \([^)]*\))?(?:, argument (\d+))?")


def _locate(f: Finding) -> tuple[int, ...]:
    """The tree element a finding's message names ("task 2 (Placing), argument 1 ..."), else ()."""
    m = _WHERE.match(f.message)
    if not m:
        return ()
    return (int(m.group(1)) - 1,) if m.group(2) is None else (int(m.group(1)) - 1, int(m.group(2)) - 1)


class TaskTree(StateView):
    def __init__(self, state: AnnotatorState, **kw):
        super().__init__(state, **kw)
        self._lines = -1

    def _changed(self, what: str) -> None:
        if what == "message":
            return
        st = self.state
        key = (st.current, None if st.current is None else st.store.version(st.current), st.element)
        if what == "cursor" and key == self._shown:
            return  # the token cursor moved: the tree is unchanged
        self._shown = key
        text = self.render_tree()
        lines = text.plain.count("\n")
        self.update(text, layout=lines != self._lines)  # a layout pass only when the height changes
        self._lines = lines

    def render_tree(self) -> Text:
        st = self.state
        ins = st.instruction
        out = Text()
        if ins is None:
            return out
        if not ins.tasks:
            out.append("no tasks yet: select the task words (shift+←/→) and press t", "dim")
            return out
        by_path: dict[tuple[int, ...], list[Finding]] = {}
        for f in st.findings(st.current):
            by_path.setdefault(_locate(f), []).append(f)
        current = st.element_path
        for path in edits.elements(ins):
            el = edits.element(ins, path)
            depth = len(path) - 1
            label = {0: f"{path[0] + 1}. ", 1: "├ ", 2: "  • "}[depth]
            style = {0: "bold cyan", 1: "green", 2: "yellow"}[depth]
            line = Text("  " * depth + label)
            line.append(el.type, style)
            line.append(f"  {el.span.start}-{el.span.end} ", "dim")
            if el.span.end < len(ins.tokens):
                line.append(repr(ins.phrase(el.span)))
            for f in by_path.get(path, ()):
                line.append(f"  {'✘' if f.severity == 'error' else '⚠'} {f.code}", "red" if f.severity == "error" else "yellow")
            if path == current:
                line.stylize("reverse")
                line = Text("▶ ").append_text(line)
            else:
                line = Text("  ").append_text(line)
            out.append_text(line)
            out.append("\n")
        return out

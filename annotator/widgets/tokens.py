"""The tokens of the open instruction with their indices, the token cursor and selection, and the current
grounding layer under them (the class under a chunk's first token, ``·`` under the rest)."""

from __future__ import annotations

from rich.text import Text
from .state_view import StateView

from tage_data import suggestions as suggested
from tage_data.grounding import chunks

from .. import edits
from ..state import AnnotatorState
from .task_tree import pronoun_for


class TokenView(StateView):
    def __init__(self, state: AnnotatorState, **kw):
        super().__init__(state, **kw)
        self._lines = -1

    def on_resize(self) -> None:
        # redraw for the new width once this layout pass is over (a relayout asked for during it is lost,
        # leaving the height of the old width)
        self._lines = -1
        self.call_after_refresh(self._changed, "open")

    def _changed(self, what: str) -> None:
        if what not in ("message", "progress"):
            # a layout pass (a full repaint) only when the number of lines changes
            text = self.render_tokens(max(self.size.width, 40))
            lines = text.plain.count("\n")
            self.update(text, layout=lines != self._lines)
            self._lines = lines

    def render_tokens(self, width: int) -> Text:
        st = self.state
        ins = st.instruction
        if ins is None:
            return Text("")
        sel = st.selection
        path = st.element_path
        focus = edits.element(ins, path).span if path is not None else None
        # a pronoun the current argument stands for (coreference) is underlined with it
        pronoun = pronoun_for(ins, path[0], focus) if path is not None and len(path) == 2 else None
        task_tokens = {i for t in ins.tasks for i in range(t.span.start, t.span.end + 1)}
        arg_tokens = {i for t in ins.tasks for a in t.arguments for i in range(a.span.start, a.span.end + 1)}
        layer = ins.layer(st.vocabulary)
        under = [""] * len(ins.tokens)
        if layer is not None:
            for c in chunks(layer.tags):
                for i in range(c.start, min(c.end, len(under) - 1) + 1):
                    under[i] = c.label if i == c.start else "·"
        hint = suggestion_row(ins, st.pending)
        chosen = st.selected_suggestion
        picked = suggested.element(ins, chosen).span if chosen is not None else None
        out = Text()
        groups: list[list[int]] = [[]]
        used = 0
        for i, tok in enumerate(ins.tokens):
            w = max(len(tok), len(str(i)), len(under[i]), len(hint[i])) + 1
            if used + w > width and groups[-1]:
                groups.append([])
                used = 0
            groups[-1].append(i)
            used += w
        for g in groups:
            idx, words, ground, hints = Text(), Text(), Text(), Text()
            for i in g:
                tok = ins.tokens[i]
                w = max(len(tok), len(str(i)), len(under[i]), len(hint[i]))
                idx.append(f"{i:<{w}} ", "dim")
                style = ""
                if i in task_tokens:
                    style = "bold cyan"
                elif i in arg_tokens:
                    style = "green"
                if focus is not None and focus.start <= i <= focus.end or i == pronoun:
                    style += " underline"
                if sel.start <= i <= sel.end and st.anchor is not None:
                    style += " on dark_blue"
                if picked is not None and picked.start <= i <= picked.end:
                    style += " italic underline"  # the words of the suggestion chosen in the tree
                if i == st.cursor:
                    style += " reverse"
                words.append(tok, style.strip() or None)
                words.append(" " * (w - len(tok) + 1))
                ground.append(f"{under[i]:<{w}} ", "magenta")
                hints.append(f"{hint[i]:<{w}} ", "dim italic")
            out.append_text(idx)
            out.append("\n")
            out.append_text(words)
            out.append("\n")
            out.append_text(ground)
            out.append("\n")
            if any(hint):
                out.append_text(hints)
                out.append("\n")
        if st.grounding_mode:
            out.append("GROUNDING MODE ", "bold reverse magenta")
        out.append(f"grounding layer {st.vocabulary}", "dim")
        if len(st.vocabularies()) > 1:
            out.append(f" (of {len(st.vocabularies())}; v switches)", "dim")
        out.append(f" · selection {sel.start}-{sel.end}: {ins.phrase(sel)!r}", "dim")
        if chosen is not None:
            el = suggested.element(ins, chosen)
            out.append(f" · suggestion ?{getattr(el, 'label', None) or el.type} {el.score:.2f} (y accepts, x rejects)",
                       "italic")
        return out


def suggestion_row(ins, refs) -> list[str]:
    """The row under the grounding row: each open suggestion as ``?name`` under its first token (``·`` under
    the rest), a chunk's class before a task's type before an argument's; blank without open suggestions."""
    row = [""] * len(ins.tokens)
    rank = {"chunk": 0, "task": 1, "argument": 2}
    owner = [3] * len(ins.tokens)
    for ref in refs:
        el = suggested.element(ins, ref)
        kind = "chunk" if ref.chunk is not None else "argument" if ref.argument is not None else "task"
        name = "?" + (el.label if kind == "chunk" else el.type)
        for i in range(el.span.start, min(el.span.end, len(row) - 1) + 1):
            if rank[kind] < owner[i]:
                row[i], owner[i] = name if i == el.span.start else "·", rank[kind]
    return row

"""The instructions before and after the open one in the queue, one line each (status, text, task types):
the context a brat user sees by scrolling the document. Hidden on terminals under 30 lines, where the
tokens and the tree need the room."""

from __future__ import annotations

from rich.text import Text

from .queue_list import STATUS_MARK
from .state_view import StateView

MIN_HEIGHT = 30


class Neighbours(StateView):
    def on_resize(self) -> None:
        self._changed("open")

    def _changed(self, what: str) -> None:
        if what not in ("open", "edit"):
            return
        st = self.state
        self.display = self.app.size.height >= MIN_HEIGHT
        if not self.display or st.current is None:
            return
        text = Text()
        if not (st.view and st.row < len(st.view) and st.view[st.row] == st.current):
            text.append(" (this instruction is not in the filtered queue)\n", "dim")
        else:
            for arrow, delta in (("↑", -1), ("↓", 1)):
                r = st.row + delta
                if 0 <= r < len(st.view):
                    i = st.view[r]
                    ins = st.store.get(i)
                    text.append(f" {arrow} {r + 1:>6} {STATUS_MARK[st.store.status(i)]} {ins.text}", "dim")
                    if ins.tasks:
                        text.append(f"  [{','.join(t.type for t in ins.tasks)}]", "dim cyan")
                else:
                    text.append(f" {arrow} ({'start' if delta < 0 else 'end'} of the queue)", "dim")
                if delta < 0:
                    text.append("\n")
        if text.plain != self._shown:
            self._shown = text.plain
            self.update(text, layout=False)

"""One line: done / total, the pace since the annotator opened, the filter, the last message."""

from __future__ import annotations

from rich.text import Text
from .state_view import StateView


class ProgressLine(StateView):
    FIRST = "progress"

    def mounted(self) -> None:
        self.set_interval(30, self._tick)

    def _changed(self, what: str) -> None:
        self._tick()

    def _tick(self) -> None:
        done, total, session, pace = self.state.progress()
        pct = 100 * done / total if total else 0.0
        t = Text()
        t.append(f" done {done:,}/{total:,} ({pct:.1f}%)", "bold")
        t.append(f" · {session} this session")
        if pace:
            t.append(f" · {pace:.0f}/h")
        if not self.state.filter.empty:
            t.append(f" · filter: {self.state.filter.describe()} ({len(self.state.view):,})", "cyan")
        if self.state.saving is not None:
            t.append(" · saving…", "bold yellow")
        elif self.state.store.dirty:
            t.append(f" · {len(self.state.store.unsaved):,} unsaved (journaled)", "yellow")
        if t.plain != self._shown:  # one fixed-height line: repaint it only when it changes, without layout
            self._shown = t.plain
            self.update(t, layout=False)


class MessageLine(StateView):
    """The last thing the annotator did or has to say."""

    FIRST = "message"

    def _changed(self, what: str) -> None:
        text = " " + self.state.message if self.state.message else ""
        if text != self._shown:
            self._shown = text
            self.update(Text(text), layout=False)

"""The queue screen: every instruction with its status and validation state, a filter, and progress."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.screen import Screen
from textual.widgets import Footer, Input, Static
from textual.worker import get_current_worker

from tage_data.errors import TageError

from ..keys import bindings
from ..state import AnnotatorState, Filter
from ..widgets.progress import MessageLine, ProgressLine
from ..widgets.queue_list import QueueList
from .base import AnnotatorScreen

# Up to this many instructions a filter that parses instructions runs at once; beyond, in a thread.
SYNC_FILTER_LIMIT = 20_000


class QueueScreen(AnnotatorScreen, Screen):
    BINDINGS = bindings("queue")

    def __init__(self, state: AnnotatorState):
        super().__init__()
        self.state = state

    def compose(self) -> ComposeResult:
        queue = QueueList(self.state, id="queue")
        ids = f" · ids start {queue.id_prefix}…" if queue.id_prefix else ""
        yield Static(f" tage annotate · {self.state.store.source} · annotator {self.state.annotator}{ids}", id="title")
        yield ProgressLine(self.state, id="progress")
        yield queue
        yield Input(placeholder="filter: words, status:todo,done type:Placing problem:TG3|error|any · enter applies · escape cancels",
                    id="search")
        yield MessageLine(self.state, id="message")
        yield Footer(compact=True)

    def on_mount(self) -> None:
        self.query_one("#search").display = False
        self.query_one(QueueList).focus()

    def action_cursor_down(self) -> None:
        self.state.move_row(1)

    def action_cursor_up(self) -> None:
        self.state.move_row(-1)

    def action_page(self, direction: int) -> None:
        self.state.move_row(direction * max(1, self.query_one(QueueList).size.height - 1))

    def action_jump(self, row: int) -> None:
        """0: the first row; -1: the last."""
        self.state.move_row(len(self.state.view) if row < 0 else -len(self.state.view))

    def action_open(self) -> None:
        if self.state.open_row():
            self.app.show_instruction()

    def action_search(self) -> None:
        box = self.query_one("#search", Input)
        box.display = True
        box.value = self.state.filter.describe()
        box.focus()

    def action_clear_filter(self) -> None:
        box = self.query_one("#search", Input)
        if box.display:
            self._close_box()
        elif not self.state.filter.empty:
            self.apply_filter(Filter())

    def _close_box(self) -> None:
        box = self.query_one("#search", Input)
        box.display = False
        box.remove_class("-invalid")
        self.query_one(QueueList).focus()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        try:
            flt = Filter.parse(event.value, self.state.inventory)
        except TageError as e:
            # the box stays open with the text, so the term can be fixed where it was typed
            event.input.add_class("-invalid")
            self.state.say(f"filter not applied: {e.message} ({e.fix})")
            return
        self._close_box()
        self.apply_filter(flt)

    def on_input_changed(self, event: Input.Changed) -> None:
        event.input.remove_class("-invalid")

    def on_key(self, event) -> None:
        box = self.query_one("#search", Input)
        if box.has_focus and event.key == "escape":
            event.stop()
            self._close_box()

    def apply_filter(self, flt: Filter) -> None:
        if not flt.needs_instruction() or len(self.state.store) <= SYNC_FILTER_LIMIT:
            self.state.set_view(flt, self.state.compute_view(flt))
            self._say_matches(flt)
            return
        self.state.say(f"filtering {len(self.state.store):,} instructions…")
        self.run_worker(lambda: self._filter_in_thread(flt), thread=True, exclusive=True, group="filter")

    def _say_matches(self, flt: Filter) -> None:
        if not flt.empty:
            n = len(self.state.view)
            self.state.say(f"{n:,} instruction{'s' if n != 1 else ''} match {flt.describe()}"
                           + ("" if n else " (escape clears the filter)"))
        else:
            self.state.say("filter cleared")

    def _filter_in_thread(self, flt: Filter) -> None:
        worker = get_current_worker()
        last = [0.0]

        def progress(done: int, of: int) -> None:
            import time

            if time.monotonic() - last[0] > 0.25:  # a few updates a second are feedback enough
                last[0] = time.monotonic()
                self.app.call_from_thread(self.state.say, f"filtering… {100 * done // max(of, 1)}% of {of:,}")

        view = self.state.compute_view(flt, cancelled=lambda: worker.is_cancelled, progress=progress)
        if view is not None:
            self.app.call_from_thread(self.state.set_view, flt, view)
            self.app.call_from_thread(self._say_matches, flt)

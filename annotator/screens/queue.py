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

# Up to this many instructions a filter that parses instructions runs at once; beyond, in a thread.
SYNC_FILTER_LIMIT = 20_000


class QueueScreen(Screen):
    BINDINGS = bindings("queue")

    def __init__(self, state: AnnotatorState):
        super().__init__()
        self.state = state

    def compose(self) -> ComposeResult:
        yield Static(f" tage annotate · {self.state.store.source} · annotator {self.state.annotator}", id="title")
        yield ProgressLine(self.state, id="progress")
        yield QueueList(self.state, id="queue")
        yield Input(placeholder="filter: words, status:todo,done type:Placing problem:TG3|error|any · enter applies · escape cancels",
                    id="search")
        yield MessageLine(self.state, id="message")
        yield Footer()

    def on_mount(self) -> None:
        self.query_one("#search").display = False
        self.query_one(QueueList).focus()

    def action_cursor_down(self) -> None:
        self.state.move_row(1)

    def action_cursor_up(self) -> None:
        self.state.move_row(-1)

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
            box.display = False
            self.query_one(QueueList).focus()
        elif not self.state.filter.empty:
            self.apply_filter(Filter())

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        try:
            flt = Filter.parse(event.value)
        except TageError as e:
            self.state.say(f"filter: {e.message} ({e.fix})")
            return
        event.input.display = False
        self.query_one(QueueList).focus()
        self.apply_filter(flt)

    def on_key(self, event) -> None:
        box = self.query_one("#search", Input)
        if box.has_focus and event.key == "escape":
            event.stop()
            box.display = False
            self.query_one(QueueList).focus()

    def apply_filter(self, flt: Filter) -> None:
        if not flt.needs_instruction() or len(self.state.store) <= SYNC_FILTER_LIMIT:
            self.state.set_view(flt, self.state.compute_view(flt))
            return
        self.state.say(f"filtering {len(self.state.store):,} instructions…")
        self.run_worker(lambda: self._filter_in_thread(flt), thread=True, exclusive=True, group="filter")

    def _filter_in_thread(self, flt: Filter) -> None:
        worker = get_current_worker()
        view = self.state.compute_view(flt, cancelled=lambda: worker.is_cancelled)
        if view is not None:
            self.app.call_from_thread(self.state.set_view, flt, view)
            self.app.call_from_thread(self.state.say, f"{len(view):,} instructions match")

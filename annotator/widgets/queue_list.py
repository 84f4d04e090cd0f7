"""The queue: one line per instruction, drawn with Textual's line API so that only visible rows are
rendered (and only visible instructions parsed), however long the queue."""

from __future__ import annotations

import os

from rich.segment import Segment
from rich.style import Style
from textual.geometry import Region, Size
from textual.scroll_view import ScrollView
from textual.strip import Strip

from tage_data.errors import TageError
from tage_data.model import Status

from ..state import AnnotatorState
from .state_view import ObservesState

STATUS_MARK = {Status.todo: "·", Status.in_progress: "…", Status.done: "✔", Status.needs_review: "?"}
STATUS_STYLE = {Status.todo: Style(dim=True), Status.in_progress: Style(color="yellow"),
                Status.done: Style(color="green"), Status.needs_review: Style(color="magenta")}


class QueueList(ObservesState, ScrollView, can_focus=True):
    COMPONENT_CLASSES = {"queue-list--cursor"}

    def __init__(self, state: AnnotatorState, **kw):
        super().__init__(**kw)
        self.state = state
        self._row = state.row
        self._lines: dict[tuple, Strip] = {}  # rendered rows, keyed by what they show
        self.id_prefix, self.id_longest = common_id_prefix(state)

    def on_mount(self) -> None:
        self.observe()
        self._resize()

    def on_unmount(self) -> None:
        self.stop_observing()

    def _resize(self) -> None:
        self.virtual_size = Size(self.size.width, len(self.state.view))

    def _changed(self, what: str) -> None:
        if what == "row":
            # moving the cursor repaints two rows, unless the list has to scroll
            old, self._row = self._row, self.state.row
            top = int(self.scroll_offset.y)
            if top <= self._row < top + self.size.height:
                self.refresh_line(old - top)
                self.refresh_line(self._row - top)
                return
            self.follow_cursor()
        elif what in ("view", "edit", "open"):
            self._row = self.state.row
            self._resize()
            self.follow_cursor()
            self.refresh()

    def on_resize(self) -> None:
        self._resize()

    def follow_cursor(self) -> None:
        row = self.state.row
        self.scroll_to_region(Region(0, row, 1, 1), animate=False, force=True)

    def render_line(self, y: int) -> Strip:
        width = self.size.width
        row = int(self.scroll_offset.y) + y
        view = self.state.view
        if row >= len(view):
            return Strip.blank(width, self.rich_style)
        i = view[row]
        store = self.state.store
        ins = store.get(i)
        key = (row, i, store.version(i), row == self.state.row, width)
        strip = self._lines.get(key)
        if strip is None:
            if len(self._lines) > 512:
                self._lines.clear()
            strip = self._lines[key] = self._render_row(row, i, ins, width)
        return strip

    def _render_row(self, row: int, i: int, ins, width: int) -> Strip:
        status = self.state.store.status(i)
        findings = self.state.findings(i)
        errors = sum(f.severity == "error" for f in findings)
        warnings = len(findings) - errors
        check = Segment(f" ✘{errors:<2}", Style(color="red")) if errors else (
            Segment(f" ⚠{warnings:<2}", Style(color="yellow")) if warnings else Segment("    "))
        tasks = ",".join(t.type for t in ins.tasks)
        id_width = max(8, min(40, width // 4, self.id_longest))
        shown_id = ins.id[len(self.id_prefix):] if ins.id.startswith(self.id_prefix) else ins.id
        head = [
            Segment(f"{row + 1:>7} ", Style(dim=True)),
            Segment(STATUS_MARK[status], STATUS_STYLE[status]),
            check,
            Segment(f" {elide(shown_id, id_width):<{id_width}} ", Style(bold=True)),
            Segment(ins.text),
        ]
        if tasks:
            head.append(Segment(f"  [{tasks}]", Style(color="cyan", dim=True)))
        if ins.suggestions is not None:  # the model's confidence: what sort:confidence and confidence: read
            low = ins.suggestions.score < 0.6
            head.append(Segment(f"  ?{ins.suggestions.score:.2f}", Style(color="red" if low else None, dim=not low, italic=True)))
        strip = Strip(head)
        base = self.get_component_rich_style("queue-list--cursor") if row == self.state.row else self.rich_style
        return strip.apply_style(base).crop_extend(0, width, base)


def elide(text: str, width: int) -> str:
    """``text`` in ``width`` characters: its start and its end (where ids differ) around an ellipsis."""
    if len(text) <= width:
        return text
    head = (width - 1) // 3
    return text[:head] + "…" + text[len(text) - (width - 1 - head):]


def common_id_prefix(state: AnnotatorState, samples: int = 64) -> tuple[str, int]:
    """The start most ids share (``alfred/train/trial_T2019``), up to a separator, judged from a sample of
    the queue, and the longest id of the sample without it. The queue shows ids without the prefix (its
    title names it); the prefix is empty when short."""
    n = len(state.store)
    if n == 0:
        return "", 8
    try:
        m = min(samples, n)
        ids = [state.store.get(k * (n - 1) // max(m - 1, 1)).id for k in range(m)]
    except TageError:
        return "", 24  # an unreadable line: the first draw reports it
    prefix = os.path.commonprefix(ids) if len(ids) > 1 else ""
    cut = max(prefix.rfind(c) for c in "/_-:") + 1
    prefix = prefix[:cut]
    if len(prefix) < 8 or not all(len(i) > len(prefix) for i in ids):
        prefix = ""
    return prefix, max(len(i) - len(prefix) for i in ids)

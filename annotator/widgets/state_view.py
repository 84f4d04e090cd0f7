"""The base of the widgets that draw the annotator's state: subscribed while mounted, redrawn on each change."""

from __future__ import annotations

from textual.widgets import Static

from ..state import AnnotatorState


class StateView(Static):
    """A Static observing :class:`AnnotatorState`. Subclasses implement ``_changed(what)``; ``FIRST`` is the
    change drawn on mount, and ``mounted()`` adds anything else a widget needs then (a timer, say)."""

    FIRST = "open"

    def __init__(self, state: AnnotatorState, **kw):
        super().__init__(**kw)
        self.state = state
        self._shown = None  # what is on screen now, so an unchanged redraw can be skipped

    def on_mount(self) -> None:
        self.state.subscribe(self._changed)
        self.mounted()
        self._changed(self.FIRST)

    def on_unmount(self) -> None:
        self.state.unsubscribe(self._changed)

    def mounted(self) -> None:
        pass

    def _changed(self, what: str) -> None:
        raise NotImplementedError

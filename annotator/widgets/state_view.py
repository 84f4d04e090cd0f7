"""The base of the widgets that draw the annotator's state: subscribed while mounted, redrawn on each change
while their screen can be seen, and caught up when it is uncovered."""

from __future__ import annotations

from textual.screen import ModalScreen
from textual.widget import Widget
from textual.widgets import Static

from ..state import AnnotatorState


def on_visible_screen(widget: Widget) -> bool:
    """True when ``widget``'s screen is on top, or shows through the modal dialogs above it."""
    mine = widget.screen
    for screen in reversed(widget.app.screen_stack):
        if screen is mine:
            return True
        if not isinstance(screen, ModalScreen):
            return False
    return False


class ObservesState:
    """Mixed into a widget that draws :class:`AnnotatorState`: ``observe()`` on mount, ``stop_observing()`` on
    unmount, ``_changed(what)`` implemented by the widget.

    A change made while the widget's screen is covered (the queue under the instruction screen) is remembered,
    not drawn: Textual forwards a covered screen's repaints to the screen on top, so the queue redrawing its
    message line after a ``ctrl+s`` in the instruction screen repainted the whole terminal, twice, in the frame
    of the key typed next (benchmarks/RESULTS.md). The screen's ``on_screen_resume`` calls ``catch_up()``."""

    state: AnnotatorState
    _missed: dict[str, None]

    def observe(self) -> None:
        self._missed = {}
        self.state.subscribe(self._observed)

    def stop_observing(self) -> None:
        self.state.unsubscribe(self._observed)

    def _observed(self, what: str) -> None:
        if on_visible_screen(self):
            self._changed(what)
        else:
            self._missed[what] = None  # an ordered set: each kind of change drawn once, in the order it came

    def catch_up(self) -> None:
        missed, self._missed = list(self._missed), {}
        for what in missed:
            self._changed(what)

    def _changed(self, what: str) -> None:
        raise NotImplementedError


def catch_up_views(screen: Widget) -> None:
    """Draw what the state views of ``screen`` missed while it was covered."""
    for widget in screen.walk_children(with_self=False):
        if isinstance(widget, ObservesState):
            widget.catch_up()


class StateView(ObservesState, Static):
    """A Static observing the state. ``FIRST`` is the change drawn on mount, and ``mounted()`` adds anything
    else a widget needs then (a timer, say)."""

    FIRST = "open"

    def __init__(self, state: AnnotatorState, **kw):
        super().__init__(**kw)
        self.state = state
        self._shown = None  # what is on screen now, so an unchanged redraw can be skipped

    def on_mount(self) -> None:
        self.observe()
        self.mounted()
        self._changed(self.FIRST)

    def on_unmount(self) -> None:
        self.stop_observing()

    def mounted(self) -> None:
        pass

"""A fuzzy picker: type to filter, enter to choose, escape to cancel; the guidelines for the highlighted
type are shown beside the list.

Enter chooses from the filter text as it is at that moment (the list is re-ranked first if a change to
the text has not reached it yet), and never when nothing matches; keys typed before the picker was ready
are delivered to it by :mod:`annotator.keyrouter`.
"""

from __future__ import annotations

from dataclasses import dataclass

from rich.markdown import Markdown
from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Input, OptionList, Static
from textual.widgets.option_list import Option

from .. import guidelines
from ..fuzzy import rank
from .base import AnnotatorScreen


@dataclass(frozen=True)
class Choice:
    name: str
    description: str = ""
    usual: bool = False  # preferred: offered first, and first among equally good matches
    tag: str = ""  # why it is preferred, shown beside it ("usual", "current type", "already on this span")


class PickerScreen(AnnotatorScreen, ModalScreen[str | None]):
    BINDINGS = [
        Binding("escape", "cancel", "cancel"),
        Binding("down", "move(1)", show=False),
        Binding("up", "move(-1)", show=False),
    ]

    def __init__(self, title: str, choices: list[Choice], show_guidelines: bool = True):
        super().__init__()
        self.title_text = title
        self.choices = sorted(choices, key=lambda c: not c.usual)  # stable: preferred first, then given order
        self.by_name = {c.name: c for c in self.choices}
        self.prefer = frozenset(c.name for c in self.choices if c.usual)
        self.show_guidelines = show_guidelines
        self.shown: list[str] = []
        self.filled_for: str | None = None  # the filter text the list was last ranked for

    def compose(self) -> ComposeResult:
        with Vertical(id="picker"):
            yield Static(Text(self.title_text, "bold"), id="picker-title")
            yield Input(placeholder="type to filter · enter chooses · escape cancels", id="picker-input")
            with Horizontal(id="picker-body"):
                yield OptionList(id="picker-options")
                if self.show_guidelines:
                    yield Static(id="picker-guide")

    def on_mount(self) -> None:
        self._fill("")
        self.query_one(Input).focus()

    def _fill(self, query: str) -> None:
        options = self.query_one(OptionList)
        self.shown = rank(query, [c.name for c in self.choices], self.prefer)
        self.filled_for = query
        options.clear_options()
        options.add_options([self._option(self.by_name[n]) for n in self.shown])
        options.highlighted = 0 if self.shown else None
        self._guide()

    def _option(self, c: Choice) -> Option:
        t = Text(c.name, "bold" if c.usual else "")
        if c.tag:
            t.append(f"  {c.tag}", "green")
        return Option(t, id=c.name)

    def _guide(self) -> None:
        if not self.show_guidelines:
            return
        name = self.highlighted()
        guide = self.query_one("#picker-guide", Static)
        if name is None:
            guide.update("")
            return
        text = guidelines.section(name) or f"**{name}**\n\n{self.by_name[name].description}"
        guide.update(Markdown(text))

    def highlighted(self) -> str | None:
        i = self.query_one(OptionList).highlighted
        return self.shown[i] if i is not None and 0 <= i < len(self.shown) else None

    def on_input_changed(self, event: Input.Changed) -> None:
        self._fill(event.value)

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        value = self.query_one(Input).value
        if self.filled_for != value:
            self._fill(value)  # never choose from a list ranked for other text than the one typed
        name = self.highlighted()
        if name is None:
            self.query_one("#picker-title", Static).update(
                Text.assemble((self.title_text, "bold"), ("  nothing matches ", "red"), (repr(value), "red bold")))
            return
        self.dismiss(name)

    def on_option_list_option_highlighted(self, event: OptionList.OptionHighlighted) -> None:
        self._guide()

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        self.dismiss(event.option.id)

    def action_move(self, delta: int) -> None:
        options = self.query_one(OptionList)
        if self.shown:
            options.highlighted = max(0, min(len(self.shown) - 1, (options.highlighted or 0) + delta))

    def action_cancel(self) -> None:
        self.dismiss(None)

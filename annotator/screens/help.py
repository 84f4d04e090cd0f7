"""Every key, from the same key map the screens use (so it stays true when keys are reconfigured), and the
guidelines."""

from __future__ import annotations

from rich.markdown import Markdown
from rich.table import Table
from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Static

from .. import guidelines
from ..keys import ACTIONS, display_key
from .base import AnnotatorScreen

GROUPS = {"queue": "Queue (list of instructions)", "instruction": "Instruction view",
          "adjudicate": "Adjudication (instruction view: several annotators' versions)", "app": "Everywhere"}


class HelpScreen(AnnotatorScreen, ModalScreen[None]):
    BINDINGS = [Binding("escape,q,question_mark", "close", "close")]

    def __init__(self, keys: dict[str, str]):
        super().__init__()
        self.keys = keys

    def compose(self) -> ComposeResult:
        # the binding ids (for a key file) take a column of their own only where there is room for it and
        # a readable description; on a narrow terminal they go under the description, dimmed
        wide = self.app.size.width >= 110
        table = Table(title="tage annotate: keys", expand=True, show_edge=False, show_header=True)
        table.add_column("key", style="bold cyan", max_width=16)
        table.add_column("does", ratio=1, min_width=30)
        if wide:
            table.add_column("binding id", style="dim", no_wrap=True)
        group = None
        for a in ACTIONS:
            where = a.id.split(".")[0]
            if where != group:
                group = where
                table.add_row("", f"[bold]{GROUPS[where]}[/]", *([""] if wide else []))
            key = display_key(self.keys.get(a.id, a.keys))
            if wide:
                table.add_row(key, a.description, a.id)
            else:
                table.add_row(key, Text.assemble(a.description, (f"  {a.id}", "dim")))
        table.add_row("", "[bold]Pickers[/]", *([""] if wide else []))
        table.add_row("type · enter · escape", "filter · choose · cancel", *([""] if wide else []))
        with VerticalScroll(id="help"):
            yield Static(table)
            yield Static(Markdown("Keys are configurable: see *docs/annotator.md* (`--keys FILE`)."))

    def action_close(self) -> None:
        self.dismiss(None)


class GuidelinesScreen(AnnotatorScreen, ModalScreen[None]):
    BINDINGS = [Binding("escape,q", "close", "close")]

    def compose(self) -> ComposeResult:
        text, _ = guidelines.load()
        with VerticalScroll(id="help"):
            yield Static(Markdown(text))

    def action_close(self) -> None:
        self.dismiss(None)

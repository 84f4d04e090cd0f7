"""A yes/no question (y or enter: yes; n or escape: no)."""

from __future__ import annotations

from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import Static

from .base import AnnotatorScreen


class ConfirmScreen(AnnotatorScreen, ModalScreen[bool]):
    BINDINGS = [
        Binding("y,enter", "answer(True)", "yes"),
        Binding("n,escape", "answer(False)", "no"),
    ]

    def __init__(self, question: str, details: list[str] = ()):
        super().__init__()
        self.question = question
        self.details = list(details)

    def compose(self) -> ComposeResult:
        text = Text(self.question + "\n\n", "bold")
        for d in self.details[:8]:
            text.append(f"  {d}\n", "red")
        if len(self.details) > 8:
            text.append(f"  … and {len(self.details) - 8} more\n", "red")
        text.append("\n y: yes   n / escape: no", "dim")
        with Vertical(id="confirm"):
            yield Static(text)

    def action_answer(self, yes: bool) -> None:
        self.dismiss(yes)

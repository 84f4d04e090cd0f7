"""``tage annotate``: the Textual app. It holds an :class:`AnnotatorState` and two screens over it."""

from __future__ import annotations

from pathlib import Path

from textual.app import App

from tage_data.errors import TageError

from .keys import bindings, effective_keys
from .screens.help import GuidelinesScreen, HelpScreen
from .screens.instruction import InstructionScreen
from .screens.queue import QueueScreen
from .state import AnnotatorState


class AnnotatorApp(App):
    CSS_PATH = [Path(__file__).parent / "styles" / "annotator.tcss"]
    TITLE = "tage annotate"
    ENABLE_COMMAND_PALETTE = False
    BINDINGS = bindings("app")

    def __init__(self, state: AnnotatorState, keymap: dict[str, str] | None = None):
        super().__init__()
        self.state = state
        self.keymap_overrides = dict(keymap or {})

    def _handle_exception(self, error: Exception) -> None:
        # A problem in the user's data (say, an unreadable line met while scrolling a lazily read queue)
        # ends the session with the CLI's one clear message instead of a traceback; edits stay in the journal.
        if isinstance(error, TageError):
            self.user_error = error
            self._return_code = 2
            self.exit(return_code=2)
            return
        super()._handle_exception(error)

    user_error: TageError | None = None

    def on_mount(self) -> None:
        if self.keymap_overrides:
            self.set_keymap(self.keymap_overrides)
        self.push_screen(QueueScreen(self.state))
        if self.state.message:
            self.notify(self.state.message, title="journal", timeout=10)

    def show_instruction(self) -> None:
        if not isinstance(self.screen, InstructionScreen):
            self.push_screen(InstructionScreen(self.state))

    # --- actions available everywhere -----------------------------------------------------------------

    def action_undo(self) -> None:
        if self.state.undo() and not isinstance(self.screen, InstructionScreen):
            self.show_instruction()

    def action_redo(self) -> None:
        if self.state.redo() and not isinstance(self.screen, InstructionScreen):
            self.show_instruction()

    def save(self) -> bool:
        try:
            self.state.save()
        except (TageError, OSError) as e:
            text = e.message if isinstance(e, TageError) else str(e)
            self.state.say(f"SAVE FAILED: {text} (your edits are safe in the journal)")
            self.notify(text, title="save failed", severity="error", timeout=15)
            return False
        return True

    def action_save(self) -> None:
        self.save()

    def action_help(self) -> None:
        self.push_screen(HelpScreen(effective_keys(self.keymap_overrides)))

    def action_guidelines(self) -> None:
        self.push_screen(GuidelinesScreen())

    def action_quit_saving(self) -> None:
        if self.save():
            self.state.close()
            self.exit()


def run(corpus: Path, *, save_to: Path | None = None, annotator: str | None = None,
        keymap: dict[str, str] | None = None) -> AnnotatorState:
    """Open ``corpus`` (replaying its journal) and run the app until the user quits."""
    state = AnnotatorState.open(corpus, save_to=save_to, annotator=annotator)
    app = AnnotatorApp(state, keymap)
    try:
        app.run()
    finally:
        state.close()
    if app.user_error is not None:
        raise app.user_error
    return state

"""``tage annotate``: the Textual app. It holds an :class:`AnnotatorState` and two screens over it.

Keys from the terminal go through :class:`annotator.keyrouter.KeyRouter` (in order, to the screen they were
typed for); saves run in a worker thread, so the screen keeps answering while one writes.
"""

from __future__ import annotations

from pathlib import Path

from textual import events
from textual.app import App
from textual.worker import Worker, WorkerState

from tage_data.errors import TageError

from .keyrouter import KeyRouter
from .keys import bindings, effective_keys
from .screens.help import GuidelinesScreen, HelpScreen
from .screens.instruction import InstructionScreen
from .screens.queue import QueueScreen
from .state import AnnotatorState, describe_save
from .suggester import Suggester


class AnnotatorApp(App):
    CSS_PATH = [Path(__file__).parent / "styles" / "annotator.tcss"]
    TITLE = "tage annotate"
    ENABLE_COMMAND_PALETTE = False
    BINDINGS = bindings("app")

    def __init__(self, state: AnnotatorState, keymap: dict[str, str] | None = None,
                 suggester: Suggester | None = None):
        super().__init__()
        self.state = state
        self.suggester = suggester  # --model: suggestions for an opened instruction that has none
        self.keymap_overrides = dict(keymap or {})
        self.key_router = KeyRouter(self, super().on_event)
        self._quitting = False
        self._save_again = False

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

    async def on_event(self, event: events.Event) -> None:
        if isinstance(event, events.Key) and not event.is_forwarded:
            self.key_router.put(event)  # delivered in order, once the screen it is for is ready
            return
        await super().on_event(event)

    def on_mount(self) -> None:
        if self.keymap_overrides:
            self.set_keymap(self.keymap_overrides)
        self.run_worker(self.key_router.run(), group="keys", name="keys")
        self.push_screen(QueueScreen(self.state))
        if self.suggester is not None:
            self.state.subscribe(self._opened)
        if self.state.message:
            self.notify(self.state.message, title="journal", timeout=10)

    def show_instruction(self) -> None:
        if not isinstance(self.screen, InstructionScreen):
            self.push_screen(InstructionScreen(self.state))

    # --- suggestions on the fly (--model) --------------------------------------------------------------

    def _opened(self, what: str) -> None:
        st, sg = self.state, self.suggester
        if what != "open" or st.current is None or not sg.wanted(st.current, st.instruction):
            return
        index, ins = st.current, st.instruction
        sg.asked.add(index)
        st.say(f"{sg.name} is suggesting… (keep working)")
        self.run_worker(lambda: self._suggest(index, ins), thread=True, group="suggest", name="suggest",
                        exit_on_error=False)

    def _suggest(self, index: int, ins) -> None:
        """In the worker thread: the model's layer, handed to the state on the UI thread."""
        try:
            layer = self.suggester(ins)
        except Exception as e:  # a model that fails leaves the annotator working without suggestions
            text = e.message if isinstance(e, TageError) else f"{type(e).__name__}: {e}"
            self.call_from_thread(self.state.say, f"no suggestions from {self.suggester.name}: {text}")
            return
        self.call_from_thread(self.state.add_suggestions, index, layer)

    def discard_typeahead(self, after: str) -> None:
        """A command was refused: keys typed after it were meant for a picker that did not open."""
        n = self.key_router.discard()
        if n:
            self.state.say(f"{self.state.message} (ignored {n} key{'s' if n > 1 else ''} typed after {after})")

    # --- actions available everywhere -----------------------------------------------------------------

    def action_undo(self) -> None:
        if self.state.undo() and not isinstance(self.screen, InstructionScreen):
            self.show_instruction()

    def action_redo(self) -> None:
        if self.state.redo() and not isinstance(self.screen, InstructionScreen):
            self.show_instruction()

    def action_save(self) -> None:
        if self.state.saving is not None:
            self._save_again = True
            self.state.say("a save is running; another follows it with what changed since")
            return
        self.start_save()

    def start_save(self) -> bool:
        """Start a save in a worker thread; False when there is nothing to save."""
        try:
            job = self.state.begin_save()
        except (TageError, OSError) as e:
            self._save_failed(e)
            return False
        if job is None:
            self.state.say("nothing to save: every change is on disk")
            return False
        self.state.say("saving…")
        self.set_timer(0.2, self._show_save_progress)
        self.run_worker(job.run, thread=True, group="save", name="save", description="save", exit_on_error=False)
        return True

    def _show_save_progress(self) -> None:
        job = self.state.saving
        if job is None:
            return
        done, total = job.progress
        self.state.say(f"saving… {done}/{total} files (keep working: every change is journaled)")
        self.set_timer(0.2, self._show_save_progress)

    def on_worker_state_changed(self, event: Worker.StateChanged) -> None:
        worker = event.worker
        if worker.name != "save" or event.state not in (WorkerState.SUCCESS, WorkerState.ERROR, WorkerState.CANCELLED):
            return
        if event.state is WorkerState.SUCCESS:
            self.state.finish_save(worker.result)
            self.state.say(describe_save(worker.result, self.state.store))
        else:
            self.state.finish_save(None)
            self._save_failed(worker.error)
            self._quitting = self._save_again = False
            return
        if self._save_again or self._quitting:
            self._save_again = False
            if self.start_save():
                return
        if self._quitting:
            self._exit_now()

    def _save_failed(self, error: BaseException | None) -> None:
        text = error.message if isinstance(error, TageError) else str(error)
        self.state.say(f"SAVE FAILED: {text} (your edits are safe in the journal)")
        self.notify(text, title="save failed", severity="error", timeout=15)

    def action_help(self) -> None:
        self.push_screen(HelpScreen(effective_keys(self.keymap_overrides)))

    def action_guidelines(self) -> None:
        self.push_screen(GuidelinesScreen())

    def action_quit_saving(self) -> None:
        """Save what changed and quit; with nothing changed, quit without writing anything."""
        self._quitting = True
        if self.state.saving is not None:
            self.state.say("saving before quitting…")
            return
        if not self.start_save():
            self._exit_now()

    def _exit_now(self) -> None:
        self.state.close()
        self.exit()


def run(corpus: Path, *, save_to: Path | None = None, annotator: str | None = None,
        keymap: dict[str, str] | None = None, suggester: Suggester | None = None) -> AnnotatorState:
    """Open ``corpus`` (replaying its journal) and run the app until the user quits."""
    return run_state(AnnotatorState.open(corpus, save_to=save_to, annotator=annotator), keymap, suggester)


def run_state(state: AnnotatorState, keymap: dict[str, str] | None = None,
              suggester: Suggester | None = None) -> AnnotatorState:
    """Run the app over an opened state until the user quits (the state is closed then)."""
    app = AnnotatorApp(state, keymap, suggester)
    try:
        app.run()
    finally:
        state.close()
    if app.user_error is not None:
        raise app.user_error
    return state

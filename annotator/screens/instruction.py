"""The instruction view: tokens (with indices, cursor, selection and grounding), the task tree, and the
validator's findings; every edit is one key (plus a picker for types)."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.screen import Screen
from textual.widgets import Footer, Static

from tage_data.inventory import load_vocabulary
from tage_data.errors import InputError


from ..keys import bindings
from ..state import AnnotatorState
from ..widgets.problems import ProblemsPanel
from ..widgets.progress import MessageLine, ProgressLine
from ..widgets.task_tree import TaskTree
from ..widgets.tokens import TokenView
from .confirm import ConfirmScreen
from .picker import Choice, PickerScreen


class InstructionScreen(Screen):
    BINDINGS = bindings("instruction")

    def __init__(self, state: AnnotatorState):
        super().__init__()
        self.state = state

    def compose(self) -> ComposeResult:
        yield Static(id="instruction-title")
        yield ProgressLine(self.state, id="progress")
        yield TokenView(self.state, id="tokens")
        with Horizontal(id="instruction-body"):
            with Vertical(id="tree-box"):
                yield TaskTree(self.state, id="tree")
            with Vertical(id="problems-box"):
                yield ProblemsPanel(self.state, id="problems")
        yield MessageLine(self.state, id="message")
        yield Footer()

    def on_mount(self) -> None:
        self.state.subscribe(self._changed)
        self._changed("open")

    def on_unmount(self) -> None:
        self.state.unsubscribe(self._changed)

    def _changed(self, what: str) -> None:
        st = self.state
        if st.current is None or what not in ("open", "edit"):
            return
        ins = st.instruction
        where = st.store.where(st.current)
        self.query_one("#instruction-title", Static).update(
            f" {ins.id} · {ins.status.value} · {where}" + (f" · last edit {ins.annotator}" if ins.annotator else ""), layout=False)

    # --- moving ---------------------------------------------------------------------------------------

    def action_move(self, delta: int) -> None:
        self.state.move_cursor(delta)

    def action_extend(self, delta: int) -> None:
        self.state.move_cursor(delta, extend=True)

    def action_element(self, delta: int) -> None:
        self.state.move_element(delta)

    def action_next(self) -> None:
        self.state.step(1)

    def action_previous(self) -> None:
        self.state.step(-1)

    def action_back(self) -> None:
        self.app.pop_screen()

    # --- pickers --------------------------------------------------------------------------------------

    def _types(self, kind: str, usual: frozenset[str] = frozenset()) -> list[Choice]:
        inv = self.state.inventory
        names = {"task": inv.task_types, "argument": inv.argument_types, "modifier": inv.modifier_types}[kind]
        return [Choice(n, inv.descriptions.get(n, ""), n in usual) for n in names]

    def _usual_arguments(self) -> frozenset[str]:
        ti = self.state.current_task
        if ti is None:
            return frozenset()
        return self.state.inventory.usual_arguments.get(self.state.instruction.tasks[ti].type, frozenset())

    def _pick(self, title: str, choices: list[Choice], then, guidelines: bool = True) -> None:
        def chosen(name: str | None) -> None:
            if name is not None:
                then(name)
        self.app.push_screen(PickerScreen(title, choices, guidelines), chosen)

    def _phrase(self) -> str:
        return repr(self.state.instruction.phrase(self.state.selection))

    def action_task(self) -> None:
        self._pick(f"task type for {self._phrase()}", self._types("task"), self.state.add_task)

    def action_argument(self) -> None:
        if self.state.current_task is None:
            self.state.say("choose a task first: mark one with t, or move to one with up/down")
            return
        self._pick(f"argument type for {self._phrase()} (task {self.state.current_task + 1})",
                   self._types("argument", self._usual_arguments()), self.state.add_argument)

    def action_reuse(self) -> None:
        """Pick a span already used in this instruction, then its argument type for the current task."""
        st = self.state
        ins = st.instruction
        if st.current_task is None:
            st.say("choose a task first: mark one with t, or move to one with up/down")
            return
        seen: dict[str, object] = {}
        for t in ins.tasks:
            for a in t.arguments:
                key = f"{a.span.start}-{a.span.end}_{ins.phrase(a.span).replace(' ', '_')}"
                seen.setdefault(key, a.span)
        if not seen:
            st.say("no argument spans to reuse yet")
            return

        def span_chosen(key: str) -> None:
            span = seen[key]
            st.cursor, st.anchor = span.end, span.start
            self._pick(f"argument type for reused {ins.phrase(span)!r} (task {st.current_task + 1})",
                       self._types("argument", self._usual_arguments()), lambda ty: st.add_argument(ty, span))

        self._pick("reuse which span?", [Choice(k, "") for k in seen], span_chosen, guidelines=False)

    def action_modifier(self) -> None:
        p = self.state.element_path
        if p is None or len(p) < 2:
            self.state.say("choose an argument first (up/down in the task tree)")
            return
        self._pick(f"modifier type for {self._phrase()}", self._types("modifier"), self.state.add_modifier)

    def action_ground(self) -> None:
        try:
            vocab = load_vocabulary(self.state.vocabulary)
        except InputError as e:
            self.state.say(f"cannot ground: {e.message}")
            return
        choices = [Choice(c.name, ", ".join(c.lexicon)) for c in vocab.classes]
        self._pick(f"{vocab.key} class for {self._phrase()}", choices, self.state.ground, guidelines=False)

    def action_grounding_mode(self) -> None:
        self.state.toggle_grounding_mode()

    def action_vocabulary(self) -> None:
        self.state.cycle_vocabulary()

    def action_edit(self) -> None:
        p = self.state.element_path
        if p is None:
            self.state.say("no element chosen (up/down in the task tree)")
            return
        kind = ("task", "argument", "modifier")[len(p) - 1]
        usual = self._usual_arguments() if kind == "argument" else frozenset()
        self._pick(f"new {kind} type", self._types(kind, usual), self.state.retype)

    # --- direct edits ---------------------------------------------------------------------------------

    def action_boundaries(self) -> None:
        self.state.respan()

    def action_delete(self) -> None:
        self.state.delete()

    def action_move_task(self, delta: int) -> None:
        self.state.move_task(delta)

    def action_review(self) -> None:
        from tage_data.model import Status

        self.state.set_status(Status.needs_review)

    def action_done(self) -> None:
        errors = self.state.errors_if_done()
        if not errors:
            self.state.mark_done()
            return

        def answered(yes: bool) -> None:
            if yes:
                self.state.mark_done()
            else:
                self.state.say("not marked done")

        self.app.push_screen(ConfirmScreen(f"This instruction has {len(errors)} validation errors. Mark it done anyway?",
                                           [f"{f.code} {f.message}" for f in errors]), answered)




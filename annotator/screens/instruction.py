"""The instruction view: tokens (with indices, cursor, selection and grounding), the task tree, and the
validator's findings; every edit is one key (plus a picker for types)."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.screen import Screen
from textual.widgets import Footer, Static

from tage_data.errors import InputError
from tage_data.inventory import load_vocabulary
from tage_data.model import Span, Status

from ..keys import bindings
from ..state import AnnotatorState
from ..versions import describe_side
from ..widgets.neighbours import Neighbours
from ..widgets.problems import ProblemsPanel
from ..widgets.progress import MessageLine, ProgressLine
from ..widgets.task_tree import TaskTree
from ..widgets.tokens import TokenView
from ..widgets.versions import VersionsPanel
from .base import AnnotatorScreen
from .confirm import ConfirmScreen
from .note import PromptScreen
from .picker import Choice, PickerScreen


def plural(n: int, what: str) -> str:
    return f"{n} {what}" + ("" if n == 1 else "s")


class InstructionScreen(AnnotatorScreen, Screen):
    BINDINGS = bindings("instruction") + bindings("adjudicate")

    def __init__(self, state: AnnotatorState):
        super().__init__()
        self.state = state

    def compose(self) -> ComposeResult:
        yield Static(id="instruction-title")
        yield ProgressLine(self.state, id="progress")
        yield Neighbours(self.state, id="neighbours")
        yield TokenView(self.state, id="tokens")
        yield VersionsPanel(self.state, id="versions")
        with Horizontal(id="instruction-body"):
            with Vertical(id="tree-box"):
                yield TaskTree(self.state, id="tree")
            with Vertical(id="problems-box"):
                yield ProblemsPanel(self.state, id="problems")
        yield MessageLine(self.state, id="message")
        yield Footer(compact=True)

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
        notes = f" · {plural(len(ins.notes), 'note')} (c)" if ins.notes else ""
        self.query_one("#instruction-title", Static).update(
            f" {ins.id} · {ins.status.value} · {where}" + (f" · last edit {ins.annotator}" if ins.annotator else "")
            + notes, layout=False)

    def refuse(self, message: str, key: str) -> None:
        """Say why a command cannot run, and drop the keys typed after it (meant for a picker that did not
        open: they must not run as commands here)."""
        self.state.say(message)
        self.app.discard_typeahead(key)

    # --- moving ---------------------------------------------------------------------------------------

    def action_move(self, delta: int) -> None:
        self.state.move_cursor(delta)

    def action_extend(self, delta: int) -> None:
        self.state.move_cursor(delta, extend=True)

    def _token(self, token: int) -> int:
        n = len(self.state.instruction.tokens)
        return n + token if token < 0 else token

    def action_move_to(self, token: int) -> None:
        self.state.move_cursor_to(self._token(token))

    def action_extend_to(self, token: int) -> None:
        self.state.move_cursor_to(self._token(token), extend=True)

    def action_element(self, delta: int) -> None:
        self.state.move_element(delta)

    def action_next(self) -> None:
        self.state.step(1)

    def action_previous(self) -> None:
        self.state.step(-1)

    def action_back(self) -> None:
        self.app.pop_screen()

    def action_find(self, extend: bool) -> None:
        """Jump to a token by typing some of its letters (``f bowl enter`` instead of arrow after arrow)."""
        st = self.state
        toks = st.instruction.tokens
        if not toks:
            self.refuse("this instruction has no tokens", "f")
            return
        # tokens after the cursor first: "the next bowl" is the usual meaning
        order = [*range(st.cursor + 1, len(toks)), *range(0, st.cursor + 1)]
        choices = [Choice(f"{i} {toks[i]}") for i in order]
        self._pick("extend the selection to which token?" if extend else "go to which token?", choices,
                   lambda name: st.move_cursor_to(int(name.split(" ", 1)[0]), extend=extend), guidelines=False)

    # --- pickers --------------------------------------------------------------------------------------

    def _types(self, kind: str, first: dict[str, str] | None = None) -> list[Choice]:
        """The inventory's types of ``kind``; those in ``first`` (name -> why) offered first, in its order."""
        inv = self.state.inventory
        names = {"task": inv.task_types, "argument": inv.argument_types, "modifier": inv.modifier_types}[kind]
        first = first or {}
        ordered = [n for n in first if n in names] + [n for n in names if n not in first]
        return [Choice(n, inv.descriptions.get(n, ""), n in first, first.get(n, "")) for n in ordered]

    def _usual_arguments(self) -> dict[str, str]:
        ti = self.state.current_task
        if ti is None:
            return {}
        usual = self.state.inventory.usual_arguments.get(self.state.instruction.tasks[ti].type, frozenset())
        return {n: "usual" for n in self.state.inventory.argument_types if n in usual}

    def _pick(self, title: str, choices: list[Choice], then, guidelines: bool = True) -> None:
        def chosen(name: str | None) -> None:
            if name is not None:
                then(name)
        self.app.push_screen(PickerScreen(title, choices, guidelines), chosen)

    def _phrase(self) -> str:
        return repr(self.state.instruction.phrase(self.state.selection))

    def action_task(self) -> None:
        if not self.state.instruction.tokens:
            self.refuse("this instruction has no tokens to annotate", "t")
            return
        self._pick(f"task type for {self._phrase()}", self._types("task"), self.state.add_task)

    def action_argument(self) -> None:
        if self.state.current_task is None:
            self.refuse("choose a task first: mark one with t, or move to one with up/down", "a")
            return
        self._pick(f"argument type for {self._phrase()} (task {self.state.current_task + 1})",
                   self._types("argument", self._usual_arguments()), self.state.add_argument)

    def action_reuse(self) -> None:
        """Pick a span already used in this instruction, then its argument type for the current task."""
        st = self.state
        ins = st.instruction
        if st.current_task is None:
            self.refuse("choose a task first: mark one with t, or move to one with up/down", "r")
            return
        seen: dict[str, Span] = {}
        types_of: dict[Span, list[str]] = {}
        for t in ins.tasks:
            for a in t.arguments:
                key = f"{a.span.start}-{a.span.end}_{ins.phrase(a.span).replace(' ', '_')}"
                seen.setdefault(key, a.span)
                types_of.setdefault(a.span, [])
                if a.type not in types_of[a.span]:
                    types_of[a.span].append(a.type)
        if not seen:
            self.refuse("no argument spans to reuse yet", "r")
            return

        def span_chosen(key: str) -> None:
            span = seen[key]
            st.cursor, st.anchor = span.end, span.start
            # the types this span already has come first: sharing usually keeps the type
            first = {n: "already on this span" for n in types_of[span]}
            first.update({n: why for n, why in self._usual_arguments().items() if n not in first})
            self._pick(f"argument type for reused {ins.phrase(span)!r} (task {st.current_task + 1})",
                       self._types("argument", first), lambda ty: st.add_argument(ty, span))

        spans = [Choice(k, ", ".join(types_of[s])) for k, s in seen.items()]
        self._pick("reuse which span?", spans, span_chosen, guidelines=False)

    def action_modifier(self) -> None:
        p = self.state.element_path
        if p is None or len(p) < 2:
            self.refuse("choose an argument first (up/down in the task tree)", "m")
            return
        self._pick(f"modifier type for {self._phrase()}", self._types("modifier"), self.state.add_modifier)

    def action_ground(self) -> None:
        try:
            vocab = load_vocabulary(self.state.vocabulary)
        except InputError as e:
            self.refuse(f"cannot ground: {e.message}", "g")
            return
        if not self.state.instruction.tokens:
            self.refuse("this instruction has no tokens to annotate", "g")
            return
        choices = [Choice(c.name, ", ".join(c.lexicon)) for c in vocab.classes]
        self._pick(f"{vocab.key} class for {self._phrase()}", choices, self.state.ground, guidelines=False)

    def action_grounding_mode(self) -> None:
        self.state.toggle_grounding_mode()

    def action_vocabulary(self) -> None:
        self.state.cycle_vocabulary()

    def action_edit(self) -> None:
        from .. import edits

        p = self.state.element_path
        if p is None:
            self.refuse("no element chosen (up/down in the task tree)", "e")
            return
        kind = ("task", "argument", "modifier")[len(p) - 1]
        current = edits.element(self.state.instruction, p).type
        first = {current: "current type"}
        if kind == "argument":
            first.update({n: why for n, why in self._usual_arguments().items() if n != current})
        self._pick(f"new {kind} type (now {current})", self._types(kind, first), self.state.retype)

    # --- notes and status -----------------------------------------------------------------------------

    def action_note(self) -> None:
        ins = self.state.instruction
        self.app.push_screen(
            PromptScreen("notes for this instruction (several: separate them with |)", " | ".join(ins.notes),
                         "enter keeps them (empty removes them) · escape cancels"),
            lambda text: None if text is None else self.state.set_notes(tuple(text.split("|"))))

    def action_review(self) -> None:
        ins = self.state.instruction
        hint = "enter marks it needs review with this note · escape cancels"
        if ins.notes:
            hint = "notes so far: " + " | ".join(ins.notes) + "\n" + hint
        self.app.push_screen(PromptScreen("needs review: why? (the guidelines ask for the reason)", "", hint),
                             lambda text: None if text is None else self.state.mark_needs_review(text))

    def action_done(self) -> None:
        errors = self.state.errors_if_done()
        if not errors:
            self._done_and_next()
            return

        def answered(yes: bool) -> None:
            if yes:
                self._done_and_next()
            else:
                self.state.say("not marked done")

        self.app.push_screen(ConfirmScreen(f"This instruction has {plural(len(errors), 'validation error')}. "
                                           "Mark it done anyway?", [f"{f.code} {f.message}" for f in errors]), answered)

    def _done_and_next(self) -> None:
        st = self.state
        if not st.set_status(Status.done):
            return
        if not st.step(1):
            st.say("marked done; that was the last instruction " + ("of the filter" if not st.filter.empty else "of the queue"))

    # --- direct edits ---------------------------------------------------------------------------------

    def action_boundaries(self) -> None:
        self.state.respan()

    def action_delete(self) -> None:
        self.state.delete()

    def action_accept(self) -> None:
        self.state.accept_suggestion()

    def action_accept_all(self) -> None:
        self.state.accept_all_suggestions()

    def action_move_task(self, delta: int) -> None:
        self.state.move_task(delta)

    # --- adjudication: several annotators' versions (annotator.versions) ------------------------------

    def _one_version(self, key: str) -> bool:
        if self.state.versions:
            return False
        self.refuse("this instruction has one version: nothing to adjudicate (tage annotate --adjudicate merges "
                    "the copies of several annotators)", key)
        return True

    def action_difference(self, delta: int) -> None:
        self.state.move_difference(delta)

    def action_take(self) -> None:
        """Pick whose side of the current difference to take (``1 ana``: the digit or the name chooses)."""
        st = self.state
        if self._one_version("o"):
            return
        rows = st.differences
        if not rows:
            self.refuse("no differences to take element by element: take a whole version (w)", "o")
            return
        row = rows[min(st.difference, len(rows) - 1)]
        choices = [Choice(f"{k} {name}", describe_side(row, name)) for k, name in enumerate(row.sides, 1)]
        where = f" of {row.where}" if row.where else ""
        self._pick(f"take whose {row.tier}{where}?", choices, lambda c: st.take_difference(c.split(" ", 1)[1]),
                   guidelines=False)

    def action_take_whole(self) -> None:
        from tage_data.codecs.spanstring import write_span_string

        st = self.state
        if self._one_version("w"):
            return
        choices = [Choice(f"{k} {a.name}", write_span_string(a.instruction.tasks) or "(no tasks)")
                   for k, a in enumerate(st.versions, 1)]
        self._pick("take whose whole version of the instruction?", choices,
                   lambda c: st.take_version(c.split(" ", 1)[1]), guidelines=False)

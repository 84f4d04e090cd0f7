"""The annotator's state: a plain object the screens observe, with no Textual in it.

It owns the corpus store, the journal, the filtered queue, the open instruction with its token cursor,
selection and current tree element, and the undo/redo stacks. Every edit goes through :meth:`apply`,
which journals (and fsyncs) the new state *before* it notifies the widgets; so whatever the screen has
shown survives a crash.
"""

from __future__ import annotations

import dataclasses
import getpass
import json
import os
import socket
import time
from bisect import bisect_left
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from tage_data.agreement.merge import Alternative
from tage_data.checks import check_instruction
from tage_data.errors import InputError, TageError
from tage_data.findings import Finding
from tage_data.inventory import DEFAULT_VOCABULARY, Inventory, load_inventory
from tage_data.model import Instruction, Span, Status
from tage_data import suggestions as suggested

from . import edits, saving
from .filters import Filter, problem_matches
from .journal import Journal, Replay
from .store import CorpusStore, journal_path
from .versions import Difference, differences, marks, recorded, versions_of

__all__ = ["AnnotatorState", "Change", "Filter", "problem_matches"]


@dataclass(frozen=True)
class Change:
    index: int
    before: Instruction
    after: Instruction
    label: str
    element_before: edits.Path | None = None  # the tree element chosen before the edit (undo goes back to it)
    element_after: edits.Path | None = None


Listener = Callable[[str], None]


@dataclass
class AnnotatorState:
    store: CorpusStore
    journal: Journal
    annotator: str
    inventory: Inventory = field(default_factory=load_inventory)
    clock: Callable[[], float] = time.monotonic
    now: Callable[[], datetime] = lambda: datetime.now(timezone.utc)
    replay: Replay | None = None

    # the queue
    view: list[int] | range = field(default_factory=list)
    order: list[int] | None = None  # the queue's order when it is not the corpus's (adjudication: disputes first)
    filter: Filter = field(default_factory=Filter)
    row: int = 0  # position in ``view``
    # the open instruction
    current: int | None = None
    cursor: int = 0
    anchor: int | None = None
    element: int = -1  # index into edits.elements(instruction); -1 = none
    vocabulary: str = DEFAULT_VOCABULARY
    grounding_mode: bool = False  # x works on the grounding chunk under the cursor, not the task tree
    difference: int = 0  # adjudication: the current row of annotator.versions.differences
    # history
    undo_stack: list[Change] = field(default_factory=list)
    redo_stack: list[Change] = field(default_factory=list)
    # progress
    started: float = 0.0
    done_at_start: int = 0
    done_this_session: set[int] = field(default_factory=set)  # marked done since opening (and still done)
    message: str = ""
    saving: saving.SaveJob | None = None  # the save running now (in a worker thread)
    last_save: saving.SaveResult | None = None

    _lock: int | None = None
    _listeners: list[Listener] = field(default_factory=list)
    _findings: dict[int, list[Finding]] = field(default_factory=dict)
    _rank: dict[int, int] = field(default_factory=dict)  # instruction -> its place in ``order``
    _versions: tuple[int, list[Alternative], list[Difference], dict] | None = None  # of one instruction

    def __repr__(self) -> str:
        return f"AnnotatorState({self.store!r}, current={self.current}, row={self.row})"

    # --- construction ------------------------------------------------------------------------------------

    @classmethod
    def open(cls, corpus: Path, *, save_to: Path | None = None, annotator: str | None = None, **kw) -> "AnnotatorState":
        """Open a corpus and replay its journal, if it has one that belongs to it. Opening writes nothing
        (apart from the lock file) unless a killed session left something to clean up."""
        store = CorpusStore.open(Path(corpus), Path(save_to) if save_to else None)
        who = annotator or default_annotator()
        lock = _lock(store.target, who)
        journal = Journal(journal_path(store.target), store.target, store.fingerprint())
        try:
            if not os.access(journal.path.parent, os.W_OK):
                raise InputError("cannot write the journal: the folder is not writable", file=str(journal.path),
                                 fix="the annotator journals every change beside the corpus; make that folder writable")
            leftovers = saving.remove_leftovers(store.target)
            replay = journal.read()
            state = cls(store=store, journal=journal, annotator=who, replay=replay, **kw)
            for e in replay.entries:
                if not 0 <= e.index < len(store) or store.get(e.index).id != e.id:
                    raise InputError(f"journal entry {e.seq} is for {e.id!r}, which is not instruction {e.index + 1} of the corpus",
                                     file=str(journal.path), fix="move the journal away if it belongs to another corpus")
                store.put(e.index, e.instruction)
        except BaseException:
            journal.close()
            os.close(lock)
            raise
        state._lock = lock
        state.view = range(len(store))
        state.started = state.clock()
        state.done_at_start = state.done_count()
        msgs = []
        if store.recovered_save:
            msgs.append("an interrupted save was rolled back to the last complete corpus")
        if leftovers:
            msgs.append(f"removed {_count(len(leftovers), 'file')} an interrupted save left behind")
        if replay.entries:
            msgs.append(f"recovered {_count(len(replay.entries), 'unsaved change')} from the journal {journal.path.name}")
        if replay.stale:
            msgs.append(f"a journal older than the corpus was set aside as {replay.stale.name}")
        state.message = "; ".join(msgs)
        return state

    def close(self) -> None:
        if self.saving is not None:
            self.saving.done.wait()  # a save thread still writing: let it finish with the journal
        self.journal.close()
        if self._lock is not None:
            os.close(self._lock)  # releases the lock
            self._lock = None

    # --- observing -------------------------------------------------------------------------------------

    def subscribe(self, listener: Listener) -> None:
        self._listeners.append(listener)

    def unsubscribe(self, listener: Listener) -> None:
        if listener in self._listeners:
            self._listeners.remove(listener)

    def _notify(self, what: str) -> None:
        for fn in list(self._listeners):
            fn(what)

    def say(self, text: str) -> None:
        self.message = text
        self._notify("message")

    # --- reading -------------------------------------------------------------------------------------

    @property
    def instruction(self) -> Instruction | None:
        return None if self.current is None else self.store.get(self.current)

    # --- adjudication: each annotator's version of the open instruction (a merged corpus's disputes) -----------

    def _adjudication(self) -> tuple:
        # the versions never change (edits leave the merge record's alternatives alone): read once per instruction
        if self.current is None:
            return None, [], [], {}
        if self._versions is None or self._versions[0] != self.current:
            alternatives = versions_of(self.instruction)
            self._versions = (self.current, alternatives, differences(alternatives),
                              marks(alternatives) if alternatives else {})
        return self._versions

    @property
    def versions(self) -> list[Alternative]:
        """Every annotator's version of the open instruction ([] unless a merge kept several)."""
        return self._adjudication()[1]

    @property
    def differences(self) -> list[Difference]:
        """The rows where the versions differ (annotator.versions)."""
        return self._adjudication()[2]

    @property
    def version_marks(self) -> dict:
        """Which versions have each element of the task tree (annotator.versions.marks)."""
        return self._adjudication()[3]

    def order_queue(self, first: list[int]) -> None:
        """Put ``first`` at the top of the queue, the rest after in corpus order (``--adjudicate``: the
        disagreements first). Filters keep this order."""
        top = set(first)
        self.order = [*first, *(i for i in range(len(self.store)) if i not in top)]
        self._rank = {i: r for r, i in enumerate(self.order)}
        self.view, self.row = self.order, 0
        self._notify("view")

    def _place(self, index: int) -> int:
        """Where ``index`` comes in the queue's order."""
        return self._rank[index] if self.order is not None else index

    def findings(self, index: int) -> list[Finding]:
        f = self._findings.get(index)
        if f is None:
            ins = self.store.get(index)
            f = check_instruction(ins, self.inventory)
            self._findings[index] = f
            if len(self._findings) > 4096:
                self._findings = {index: f}
        return f

    def done_count(self) -> int:
        return self.store.status_counts().get(Status.done, 0)

    def progress(self) -> tuple[int, int, int, float]:
        """(done, total, done since opening, per hour since opening)."""
        done = self.done_count()
        session = len(self.done_this_session)
        hours = max(self.clock() - self.started, 1e-9) / 3600
        return done, len(self.store), session, (session / hours if session > 0 else 0.0)

    @property
    def selection(self) -> Span:
        a = self.cursor if self.anchor is None else self.anchor
        return Span(start=min(a, self.cursor), end=max(a, self.cursor))

    @property
    def element_path(self) -> edits.Path | None:
        ins = self.instruction
        if ins is None:
            return None
        paths = edits.elements(ins)
        return paths[self.element] if 0 <= self.element < len(paths) else None

    @property
    def pending(self) -> list[suggested.Ref]:
        """The open instruction's suggestions still open (tage_data.suggestions.pending), in display order:
        the tree's selectable rows are its elements, then these."""
        ins = self.instruction
        return suggested.pending(ins) if ins is not None else []

    @property
    def selected_suggestion(self) -> suggested.Ref | None:
        """The suggestion the tree's cursor is on (None when it is on an element, or nowhere)."""
        ins = self.instruction
        if ins is None or self.element < 0:
            return None
        k = self.element - len(edits.elements(ins))
        refs = self.pending if k >= 0 else []
        return refs[k] if 0 <= k < len(refs) else None

    @property
    def current_task(self) -> int | None:
        p = self.element_path
        return None if p is None else p[0]

    def vocabularies(self) -> list[str]:
        ins = self.instruction
        names = [g.vocabulary for g in ins.grounding] if ins else []
        return names or [self.vocabulary]

    # --- the queue -----------------------------------------------------------------------------------

    def set_view(self, flt: Filter, view: list[int] | range) -> None:
        """Show ``view``; the cursor stays on the instruction it was on (or the next one the view holds)."""
        at = self.view[self.row] if self.view and 0 <= self.row < len(self.view) else 0
        newly_sorted = flt.sort is not None and flt.sort != self.filter.sort
        self.filter, self.view = flt, view
        if flt.sort and view:  # not in queue order, so no bisecting; a new order starts at its top (most uncertain)
            self.row = 0 if newly_sorted or at not in view else view.index(at)
        else:
            self.row = min(bisect_left(view, self._place(at), key=self._place), max(len(view) - 1, 0)) if view else 0
        self._notify("view")

    def matches(self, i: int, flt: Filter) -> bool:
        """Does instruction ``i`` pass ``flt``? (parses it only when the filter needs more than its status)"""
        if flt.status and self.store.status(i) not in flt.status:
            return False
        if not flt.needs_instruction():
            return True
        ins = self.store.get(i)
        if flt.text and flt.text not in ins.text.lower() and flt.text not in ins.id.lower():
            return False
        if flt.task_type and not any(t.type.lower() == flt.task_type.lower() for t in ins.tasks):
            return False
        if flt.problem and not problem_matches(self.findings(i), flt.problem):
            return False
        if flt.confidence and not flt.confidence_matches(ins.suggestions.score if ins.suggestions else None):
            return False
        return True

    def _uncertainty_order(self, view: list[int]) -> list[int]:
        """``view`` by the suggestion layer's score, lowest first; instructions without one last; ties in
        queue order (sort:confidence)."""
        def score(i: int) -> float:
            layer = self.store.get(i).suggestions
            return layer.score if layer is not None else 2.0
        return sorted(view, key=lambda i: (score(i), self._place(i)))

    def compute_view(self, flt: Filter, cancelled: Callable[[], bool] = lambda: False,
                     progress: Callable[[int, int], None] | None = None) -> list[int] | range | None:
        """The positions that pass ``flt`` (None when ``cancelled``); ``progress(done, of)`` now and then."""
        queue = self.order if self.order is not None else range(len(self.store))
        if flt.empty:
            return queue
        candidates: set[int] | None = None
        for pattern in flt.byte_patterns():
            found = self.store.raw_matches(pattern)
            if found is not None:
                candidates = found if candidates is None else candidates & found
        order = queue if candidates is None else sorted(candidates | set(self.store.overlay), key=self._place)
        out = []
        for k, i in enumerate(order):
            if k % 2048 == 0:
                if cancelled():
                    return None
                if progress is not None:
                    progress(k, len(order))
            if self.matches(i, flt):
                out.append(i)
        if flt.sort == "confidence":
            if cancelled():
                return None
            out = self._uncertainty_order(out)
        return out

    def move_row(self, delta: int) -> None:
        if self.view:
            self.row = max(0, min(len(self.view) - 1, self.row + delta))
        self._notify("row")

    # --- the open instruction ------------------------------------------------------------------------

    def open_instruction(self, index: int) -> None:
        self.current = index
        self.cursor, self.anchor, self.element, self.difference = 0, None, -1, 0
        ins = self.store.get(index)
        if ins.grounding and not ins.layer(self.vocabulary):
            self.vocabulary = ins.grounding[0].vocabulary
        self._notify("open")

    def open_row(self) -> bool:
        if not self.view:
            return False
        self.open_instruction(self.view[self.row])
        return True

    def step(self, delta: int) -> bool:
        """Next/previous instruction in the queue."""
        if not self.view:
            return False
        if self.current is not None and self.row < len(self.view) and self.view[self.row] != self.current:
            # the open instruction left the view (filter changed): continue from the nearest row
            self.row = min(range(len(self.view)), key=lambda r: abs(self._place(self.view[r]) - self._place(self.current)))
        r = self.row + delta
        if not 0 <= r < len(self.view):
            self.say("no more instructions in this direction")
            return False
        self.row = r
        self.open_instruction(self.view[r])
        return True

    def move_cursor(self, delta: int, extend: bool = False) -> None:
        self.move_cursor_to(self.cursor + delta, extend)

    def move_cursor_to(self, token: int, extend: bool = False) -> None:
        """Put the token cursor on ``token`` (clamped); ``extend`` grows the selection instead of moving it."""
        ins = self.instruction
        if ins is None or not ins.tokens:
            return
        if extend and self.anchor is None:
            self.anchor = self.cursor
        elif not extend:
            self.anchor = None
        self.cursor = max(0, min(len(ins.tokens) - 1, token))
        self._notify("cursor")

    def move_element(self, delta: int) -> None:
        ins = self.instruction
        if ins is None:
            return
        n = len(edits.elements(ins)) + len(suggested.pending(ins))
        self.element = -1 if n == 0 else max(0, min(n - 1, self.element + delta))
        self._notify("cursor")

    def _select_path(self, ins: Instruction, path: edits.Path | None) -> None:
        paths = edits.elements(ins)
        rows = len(paths) + len(suggested.pending(ins))  # the tree's rows: elements, then suggestions
        self.element = paths.index(path) if path in paths else min(self.element, rows - 1)

    # --- editing -------------------------------------------------------------------------------------

    def apply(self, new: Instruction, label: str, index: int | None = None, path: edits.Path | None = None,
              *, record: bool = True) -> bool:
        """Journal an edit, then make it visible. A todo instruction becomes in progress on its first edit.
        Returns False (and shows nothing) when the journal cannot be written: an edit that is not durable is
        not made."""
        index = self.current if index is None else index
        before = self.store.get(index)
        chosen = self.element_path if index == self.current else None
        if record and new.status is Status.todo:
            new = new.model_copy(update={"status": Status.in_progress})
        new = new.model_copy(update={"annotator": self.annotator, "updated_at": self.now()})
        new = recorded(new)  # a disputed instruction: whose version each element now is
        try:
            self.journal.append(index, new, label)  # durable before anything shows it
        except OSError as e:
            self.say(f"NOT CHANGED: cannot write the journal {self.journal.path}: {e.strerror}")
            return False
        self._put(index, before, new)
        if index == self.current:
            self._select_path(new, path)
            self.anchor = None
        if record:
            self.undo_stack.append(Change(index, before, new, label, chosen, self.element_path))
            self.redo_stack.clear()
        self.message = label
        self._notify("edit")
        return True

    def _put(self, index: int, before: Instruction, new: Instruction) -> None:
        self.store.put(index, new)
        self._findings.pop(index, None)
        if new.status is Status.done and before.status is not Status.done:
            self.done_this_session.add(index)
        elif new.status is not Status.done:
            self.done_this_session.discard(index)

    def _require(self) -> Instruction:
        ins = self.instruction
        if ins is None:
            raise LookupError("no instruction is open")
        return ins

    def _has_tokens(self) -> bool:
        if not self._require().tokens:
            self.say("this instruction has no tokens to annotate")
            return False
        return True

    def add_task(self, type_: str) -> None:
        if not self._has_tokens():
            return
        new, path = edits.add_task(self._require(), self.selection, type_)
        self.apply(new, f"add task {type_} {self.selection}", path=path)

    def add_argument(self, type_: str, span: Span | None = None) -> bool:
        ins = self._require()
        ti = self.current_task
        if ti is None:
            self.say("choose a task first: mark one with t, or move to one with up/down")
            return False
        if not self._has_tokens():
            return False
        span = span or self.selection
        new, path = edits.add_argument(ins, ti, span, type_)
        self.apply(new, f"add argument {type_} {span} to task {ti + 1}", path=path)
        return True

    def add_modifier(self, type_: str) -> bool:
        ins = self._require()
        path = self.element_path
        if path is None or len(path) < 2:
            self.say("choose an argument first (up/down in the task tree)")
            return False
        new, mpath = edits.add_modifier(ins, path[0], path[1], self.selection, type_)
        self.apply(new, f"add modifier {type_} {self.selection}", path=mpath)
        return True

    def ground(self, label: str) -> None:
        if not self._has_tokens():
            return
        new = edits.ground(self._require(), self.vocabulary, self.selection, label)
        self.apply(new, f"ground {self.selection} as {label} ({self.vocabulary})", path=self.element_path)

    def retype(self, type_: str) -> bool:
        path = self.element_path
        if path is None:
            self.say("no element chosen (up/down in the task tree)")
            return False
        self.apply(edits.retype(self._require(), path, type_), f"change type to {type_}", path=path)
        return True

    def respan(self) -> bool:
        path = self.element_path
        if path is None:
            self.say("no element chosen (up/down in the task tree)")
            return False
        span = self.selection
        self.apply(edits.respan(self._require(), path, span), f"set span to {span}", path=path)
        return True

    def move_difference(self, delta: int) -> bool:
        rows = self.differences
        if not rows:
            self.say("no differences between the versions here" if self.versions else
                     "this instruction has one version: nothing to adjudicate")
            return False
        self.difference = max(0, min(len(rows) - 1, self.difference + delta))
        self._notify("cursor")
        return True

    def take_version(self, name: str) -> bool:
        """The whole instruction as ``name`` annotated it (status done; the record says whose it is)."""
        try:
            new = edits.take_version(self._require(), name)
        except TageError as e:
            self.say(f"{e.message} ({e.fix})" if e.fix else e.message)
            return False
        return self.apply(new, f"take the version of {name}")

    def take_difference(self, name: str) -> bool:
        """The current difference (row) as ``name`` has it; the rest of the instruction stays."""
        rows = self.differences
        if not rows:
            return self.move_difference(0)
        row = rows[min(self.difference, len(rows) - 1)]
        try:
            new = edits.take_difference(self._require(), row, name)
        except LookupError as e:
            self.say(f"cannot take {name}'s version: {e.args[0]} (take a whole version, w, or edit)")
            return False
        return self.apply(new, f"take the {row.tier} of {name}" + (f" ({row.where})" if row.where else ""),
                          path=self.element_path)

    def toggle_grounding_mode(self) -> None:
        self.grounding_mode = not self.grounding_mode
        self.say(f"grounding mode {'on' if self.grounding_mode else 'off'} ({self.vocabulary})")
        self._notify("cursor")

    # --- suggestions (tage_data.suggestions): accepting turns one into a normal element ------------------

    def _suggestion_label(self, ref: suggested.Ref) -> str:
        el = suggested.element(self._require(), ref)
        what = f"grounding {el.label}" if ref.chunk is not None else ("argument " if ref.argument is not None else "task ") + el.type
        return f"{what} {el.span.start}-{el.span.end}"

    def accept_suggestion(self) -> bool:
        """Accept the suggestion the tree's cursor is on; the cursor goes to the next open one."""
        ref = self.selected_suggestion
        if ref is None:
            self.say("no suggestion chosen: move to one with up/down (A accepts them all)")
            return False
        ins = self._require()
        at = self.element - len(edits.elements(ins))
        new = suggested.accept(ins, ref)
        if not self.apply(new, f"accept suggested {self._suggestion_label(ref)}", path=None):
            return False
        self._select_suggestion(at)
        return True

    def accept_all_suggestions(self) -> bool:
        ins = self._require()
        n = len(suggested.pending(ins))
        if n == 0:
            self.say("no open suggestions here" if ins.suggestions is not None else
                     "this instruction has no suggestions (tage preannotate, or tage annotate --model)")
            return False
        return self.apply(suggested.accept_all(ins), f"accept {_count(n, 'suggestion')}", path=self.element_path)

    def reject_suggestion(self) -> bool:
        ref = self.selected_suggestion
        if ref is None:
            return False
        ins = self._require()
        at = self.element - len(edits.elements(ins))
        label = f"reject suggested {self._suggestion_label(ref)}"
        if not self.apply(suggested.reject(ins, ref), label, path=None):
            return False
        self._select_suggestion(at)
        return True

    def add_suggestions(self, index: int, layer: suggested.SuggestionLayer) -> bool:
        """A model's layer for instruction ``index``, made while it was open (``tage annotate --model``).
        Journaled, but not an edit: it changes neither who edited the instruction nor its status, is not
        undone by u, and the undo and redo records of the instruction get it too (undo must not take it away).
        False when the instruction got a layer meanwhile."""
        before = self.store.get(index)
        if before.suggestions is not None:
            return False
        new = suggested.with_suggestions(before, layer)
        try:
            self.journal.append(index, new, f"suggestions from {layer.model.name}")
        except OSError as e:
            self.say(f"suggestions not kept: cannot write the journal {self.journal.path}: {e.strerror}")
            return False
        self._put(index, before, new)

        def carrying(c: Change) -> Change:
            if c.index != index:
                return c
            b = c.before if c.before.suggestions is not None else suggested.with_suggestions(c.before, layer)
            a = c.after if c.after.suggestions is not None else suggested.with_suggestions(c.after, layer)
            return dataclasses.replace(c, before=b, after=a)

        self.undo_stack[:] = [carrying(c) for c in self.undo_stack]
        self.redo_stack[:] = [carrying(c) for c in self.redo_stack]
        n = len(suggested.pending(new))
        self.message = f"{layer.model.name} suggests {_count(n, 'element')} (confidence {layer.score:.2f}): y, A, x"
        self._notify("edit")
        return True

    def _select_suggestion(self, k: int) -> None:
        """The tree's cursor on the k-th open suggestion (the last when fewer are left; else the last row)."""
        ins = self._require()
        paths, refs = edits.elements(ins), suggested.pending(ins)
        self.element = len(paths) + min(k, len(refs) - 1) if refs else len(paths) - 1
        self._notify("cursor")

    def delete(self) -> bool:
        if not self.grounding_mode and self.selected_suggestion is not None:
            return self.reject_suggestion()  # x on a suggestion rejects it
        ins = self._require()
        path = None if self.grounding_mode else self.element_path
        if path is not None:
            parent = path[:-1] or None
            self.apply(edits.delete(ins, path), f"delete {'task argument modifier'.split()[len(path) - 1]}", path=parent)
            return True
        new = edits.unground(ins, self.vocabulary, self.cursor)
        if new is None:
            self.say("nothing to delete here: choose an element (up/down) or put the cursor on a grounded chunk")
            return False
        self.apply(new, f"remove grounding at token {self.cursor}")
        return True

    def move_task(self, delta: int) -> bool:
        ti = self.current_task
        if ti is None:
            self.say("choose a task first (up/down)")
            return False
        new, tj = edits.move_task(self._require(), ti, delta)
        if tj == ti:
            return False
        self.apply(new, f"move task {ti + 1} to {tj + 1}", path=(tj,))
        return True

    def set_status(self, status: Status, notes: tuple[str, ...] | None = None) -> bool:
        ins = self._require()
        update = {"status": status} if notes is None else {"status": status, "notes": notes}
        label = f"mark {status.value}" + (" with a note" if notes else "")
        return self.apply(ins.model_copy(update=update), label, path=self.element_path, record=True)

    def mark_done(self) -> None:
        self.set_status(Status.done)

    def mark_needs_review(self, note: str) -> bool:
        """Needs review, with the reason as a note (required when there are no tasks yet: without one the
        instruction would be an error, TG603)."""
        ins = self._require()
        note = note.strip()
        if not note and not ins.tasks:
            self.say("say why in a note: an instruction without tasks needs one to be marked needs review")
            return False
        notes = ins.notes + ((note,) if note and note not in ins.notes else ())
        return self.set_status(Status.needs_review, notes)

    def set_notes(self, notes: tuple[str, ...]) -> bool:
        ins = self._require()
        notes = tuple(n.strip() for n in notes if n.strip())
        if notes == ins.notes:
            self.say("notes unchanged")
            return False
        return self.apply(ins.model_copy(update={"notes": notes}), "edit notes" if notes else "remove notes",
                          path=self.element_path)

    def errors_if_done(self) -> list[Finding]:
        """The validator's errors for the open instruction as it would be once marked done."""
        ins = self._require().model_copy(update={"status": Status.done})
        return [f for f in check_instruction(ins, self.inventory) if f.severity == "error"]

    def cycle_vocabulary(self) -> None:
        names = self.vocabularies()
        i = names.index(self.vocabulary) if self.vocabulary in names else -1
        self.vocabulary = names[(i + 1) % len(names)]
        self.message = f"grounding layer: {self.vocabulary}"
        self._notify("layer")  # the tokens show the other layer's classes, the tree its groundings

    # --- history --------------------------------------------------------------------------------------

    def undo(self) -> bool:
        if not self.undo_stack:
            self.say("nothing to undo")
            return False
        c = self.undo_stack.pop()
        self.redo_stack.append(c)
        self._restore(c.index, c.before, f"undo: {c.label}", c.element_before)
        return True

    def redo(self) -> bool:
        if not self.redo_stack:
            self.say("nothing to redo")
            return False
        c = self.redo_stack.pop()
        self.undo_stack.append(c)
        self._restore(c.index, c.after, f"redo: {c.label}", c.element_after)
        return True

    def _restore(self, index: int, ins: Instruction, label: str, path: edits.Path | None) -> None:
        if index != self.current:
            # undo reaches across instruction switches: show the instruction it changes
            self.current = index
            self.cursor, self.anchor, self.element = 0, None, -1
            if index in self.view:
                self.row = self.view.index(index) if isinstance(self.view, list) else index
            self._notify("open")
        # restoring writes the old state back verbatim (its annotator and timestamp too)
        before = self.store.get(index)
        try:
            self.journal.append(index, ins, label)
        except OSError as e:
            self.say(f"NOT CHANGED: cannot write the journal {self.journal.path}: {e.strerror}")
            return
        self._put(index, before, ins)
        # the element chosen when the edit was made, so that the next a or m goes where it went then
        self._select_path(ins, path)
        self.message = label
        self._notify("edit")

    # --- saving ---------------------------------------------------------------------------------------

    def begin_save(self) -> saving.SaveJob | None:
        """Plan a save of what is unsaved (None: nothing is); run the job in a thread, then finish_save."""
        if self.saving is not None:
            raise RuntimeError("a save is already running")
        self.saving = saving.begin(self.store, self.journal)
        if self.saving is not None:
            self._notify("progress")
        return self.saving

    def finish_save(self, result: saving.SaveResult | None) -> None:
        """On the UI thread, once the job ran (``None``: it failed; the edits stay unsaved and journaled)."""
        self.saving = None
        if result is not None:
            self.store.saved(result.segments, result.manifest, result.versions)
            self.last_save = result
        self._notify("progress")

    def save(self) -> bool:
        """Save now, on this thread (tests and scripts; the app saves in a worker). False: nothing to save."""
        job = self.begin_save()
        if job is None:
            self.say("nothing to save")
            return False
        try:
            result = job.run()
        except BaseException:
            self.finish_save(None)
            raise
        self.finish_save(result)
        self.say(describe_save(result, self.store))
        return True


def describe_save(result: saving.SaveResult, store: CorpusStore) -> str:
    if not result.changed:
        return f"saved: {store.target} already held every change"
    mb = result.bytes_written / 1e6
    return (f"saved {_count(len(result.versions), 'change')} to {store.target} "
            f"({_count(result.files_written, 'file')}, {mb:.1f} MB, {result.seconds:.2f} s)")


def _count(n: int, what: str) -> str:
    return f"{n:,} {what}" + ("" if n == 1 else "s")


def _lock(target: Path, annotator: str) -> int:
    """Hold ``<corpus>.lock`` for the session: two annotators on one corpus would interleave one journal.
    The kernel drops the lock when the process dies, even by SIGKILL; the file says who holds it."""
    import fcntl

    path = target.with_name(target.name + ".lock")
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as e:
        raise InputError(f"cannot create the lock file: {e.strerror}", file=str(path),
                         fix="the annotator needs to write beside the corpus; make that folder writable") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        holder = _lock_holder(fd)
        os.close(fd)
        raise InputError(f"another annotator has this corpus open{holder}", file=str(target),
                         fix="close the other `tage annotate`, or annotate a copy (merge them later)") from None
    info = {"annotator": annotator, "pid": os.getpid(), "host": socket.gethostname(),
            "since": datetime.now(timezone.utc).isoformat(timespec="seconds")}
    os.ftruncate(fd, 0)
    os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
    return fd


def _lock_holder(fd: int) -> str:
    try:
        info = json.loads(os.pread(fd, 4096, 0) or b"{}")
        return f" ({info['annotator']}, process {info['pid']} on {info['host']}, since {info['since']})"
    except (OSError, ValueError, KeyError, TypeError):
        return ""


def default_annotator() -> str:
    return os.environ.get("TAGE_ANNOTATOR") or os.environ.get("USER") or _login() or "anonymous"


def _login() -> str | None:
    try:
        return getpass.getuser()
    except Exception:  # no passwd entry in some containers
        return None

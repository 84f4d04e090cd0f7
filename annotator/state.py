"""The annotator's state: a plain object the screens observe, with no Textual in it.

It owns the corpus store, the journal, the filtered queue, the open instruction with its token cursor,
selection and current tree element, and the undo/redo stacks. Every edit goes through :meth:`apply`,
which journals (and fsyncs) the new state *before* it notifies the widgets; so whatever the screen has
shown survives a crash.
"""

from __future__ import annotations

import getpass
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from tage_data.checks import check_instruction
from tage_data.errors import InputError
from tage_data.findings import Finding
from tage_data.inventory import DEFAULT_VOCABULARY, Inventory, load_inventory
from tage_data.model import Instruction, Span, Status

from . import edits
from .journal import Journal, Replay
from .store import CorpusStore, journal_path


@dataclass(frozen=True)
class Change:
    index: int
    before: Instruction
    after: Instruction
    label: str


@dataclass
class Filter:
    """The queue filter, parsed from the search box: words, ``status:``, ``type:`` and ``problem:`` terms."""

    text: str = ""
    status: frozenset[Status] = frozenset()
    task_type: str | None = None
    problem: str | None = None  # a code prefix (TG3), "error", "warning" or "any"

    @classmethod
    def parse(cls, query: str) -> "Filter":
        words, statuses, task_type, problem = [], set(), None, None
        for part in query.split():
            key, sep, value = part.partition(":")
            key = key.lower()
            if sep and key == "status":
                for v in value.split(","):
                    try:
                        statuses.add(Status(v.replace("-", "_")))
                    except ValueError:
                        raise InputError(f"unknown status {v!r}", fix="use todo, in_progress, done or needs_review") from None
            elif sep and key == "type":
                task_type = value
            elif sep and key == "problem":
                problem = value or "any"
            else:
                words.append(part.lower())
        return cls(" ".join(words), frozenset(statuses), task_type, problem)

    @property
    def empty(self) -> bool:
        return not (self.text or self.status or self.task_type or self.problem)

    def needs_instruction(self) -> bool:
        return bool(self.text or self.task_type or self.problem)

    def describe(self) -> str:
        parts = [self.text] if self.text else []
        parts += [f"status:{','.join(sorted(s.value for s in self.status))}"] if self.status else []
        parts += [f"type:{self.task_type}"] if self.task_type else []
        parts += [f"problem:{self.problem}"] if self.problem else []
        return " ".join(parts)


def problem_matches(findings: list[Finding], problem: str) -> bool:
    p = problem.lower()
    if p == "any":
        return bool(findings)
    if p in ("error", "errors"):
        return any(f.severity == "error" for f in findings)
    if p in ("warning", "warnings"):
        return any(f.severity == "warning" for f in findings)
    return any(f.code.lower().startswith(p) for f in findings)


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
    filter: Filter = field(default_factory=Filter)
    row: int = 0  # position in ``view``
    # the open instruction
    current: int | None = None
    cursor: int = 0
    anchor: int | None = None
    element: int = -1  # index into edits.elements(instruction); -1 = none
    vocabulary: str = DEFAULT_VOCABULARY
    grounding_mode: bool = False  # x works on the grounding chunk under the cursor, not the task tree
    # history
    undo_stack: list[Change] = field(default_factory=list)
    redo_stack: list[Change] = field(default_factory=list)
    # progress
    started: float = 0.0
    done_at_start: int = 0
    message: str = ""

    _lock: int | None = None
    _listeners: list[Listener] = field(default_factory=list)
    _findings: dict[int, list[Finding]] = field(default_factory=dict)

    # --- construction ------------------------------------------------------------------------------------

    @classmethod
    def open(cls, corpus: Path, *, save_to: Path | None = None, annotator: str | None = None, **kw) -> "AnnotatorState":
        """Open a corpus and replay its journal, if it has one that belongs to it."""
        store = CorpusStore.open(Path(corpus), Path(save_to) if save_to else None)
        lock = _lock(store.target)
        journal = Journal(journal_path(store.target), store.target, store.fingerprint())
        try:
            replay = journal.read()
            state = cls(store=store, journal=journal, annotator=annotator or default_annotator(), replay=replay, **kw)
            for e in replay.entries:
                if not 0 <= e.index < len(store) or store.get(e.index).id != e.id:
                    raise InputError(f"journal entry {e.seq} is for {e.id!r}, which is not instruction {e.index + 1} of the corpus",
                                     file=str(journal.path), fix="move the journal away if it belongs to another corpus")
                store.put(e.index, e.instruction)
            try:
                journal.open_for_append(keep_existing=bool(replay.entries))
            except OSError as e:
                raise InputError(f"cannot write the journal: {e.strerror}", file=str(journal.path),
                                 fix="the annotator journals every change beside the corpus; make that folder writable") from None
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
        if replay.entries:
            msgs.append(f"recovered {len(replay.entries)} unsaved changes from the journal {journal.path.name}")
        if replay.stale:
            msgs.append(f"a journal older than the corpus was set aside as {replay.stale.name}")
        state.message = "; ".join(msgs)
        return state

    def close(self) -> None:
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

    def findings(self, index: int) -> list[Finding]:
        f = self._findings.get(index)
        if f is None:
            f = self._findings[index] = check_instruction(self.store.get(index), self.inventory)
            if len(self._findings) > 4096:
                self._findings = {index: f}
        return f

    def done_count(self) -> int:
        return self.store.status_counts().get(Status.done, 0)

    def progress(self) -> tuple[int, int, int, float]:
        """(done, total, done since opening, per hour since opening)."""
        done = self.done_count()
        session = done - self.done_at_start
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
    def current_task(self) -> int | None:
        p = self.element_path
        return None if p is None else p[0]

    def vocabularies(self) -> list[str]:
        ins = self.instruction
        names = [g.vocabulary for g in ins.grounding] if ins else []
        return names or [self.vocabulary]

    # --- the queue -----------------------------------------------------------------------------------

    def set_view(self, flt: Filter, view: list[int] | range) -> None:
        self.filter, self.view, self.row = flt, view, 0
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
        return True

    def compute_view(self, flt: Filter, cancelled: Callable[[], bool] = lambda: False) -> list[int] | range | None:
        if flt.empty:
            return range(len(self.store))
        out = []
        for i in range(len(self.store)):
            if i % 2048 == 0 and cancelled():
                return None
            if self.matches(i, flt):
                out.append(i)
        return out

    def move_row(self, delta: int) -> None:
        if self.view:
            self.row = max(0, min(len(self.view) - 1, self.row + delta))
        self._notify("row")

    # --- the open instruction ------------------------------------------------------------------------

    def open_instruction(self, index: int) -> None:
        self.current = index
        self.cursor, self.anchor, self.element = 0, None, -1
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
            self.row = min(range(len(self.view)), key=lambda r: abs(self.view[r] - self.current))
        r = self.row + delta
        if not 0 <= r < len(self.view):
            self.say("no more instructions in this direction")
            return False
        self.row = r
        self.open_instruction(self.view[r])
        return True

    def move_cursor(self, delta: int, extend: bool = False) -> None:
        ins = self.instruction
        if ins is None or not ins.tokens:
            return
        if extend and self.anchor is None:
            self.anchor = self.cursor
        elif not extend:
            self.anchor = None
        self.cursor = max(0, min(len(ins.tokens) - 1, self.cursor + delta))
        self._notify("cursor")

    def move_element(self, delta: int) -> None:
        ins = self.instruction
        if ins is None:
            return
        n = len(edits.elements(ins))
        self.element = -1 if n == 0 else max(0, min(n - 1, self.element + delta))
        self._notify("cursor")

    def _select_path(self, ins: Instruction, path: edits.Path | None) -> None:
        paths = edits.elements(ins)
        self.element = paths.index(path) if path in paths else min(self.element, len(paths) - 1)

    # --- editing -------------------------------------------------------------------------------------

    def apply(self, new: Instruction, label: str, index: int | None = None, path: edits.Path | None = None,
              *, record: bool = True) -> None:
        """Journal an edit, then make it visible. A todo instruction becomes in progress on its first edit."""
        index = self.current if index is None else index
        before = self.store.get(index)
        if record and new.status is Status.todo:
            new = new.model_copy(update={"status": Status.in_progress})
        new = new.model_copy(update={"annotator": self.annotator, "updated_at": self.now()})
        self.journal.append(index, new, label)  # durable before anything shows it
        self.store.put(index, new)
        self._findings.pop(index, None)
        if record:
            self.undo_stack.append(Change(index, before, new, label))
            self.redo_stack.clear()
        if index == self.current:
            self._select_path(new, path)
            self.anchor = None
        self.message = label
        self._notify("edit")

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

    def toggle_grounding_mode(self) -> None:
        self.grounding_mode = not self.grounding_mode
        self.say(f"grounding mode {'on' if self.grounding_mode else 'off'} ({self.vocabulary})")
        self._notify("cursor")

    def delete(self) -> bool:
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

    def set_status(self, status: Status) -> None:
        ins = self._require()
        self.apply(ins.model_copy(update={"status": status}), f"mark {status.value}", path=self.element_path, record=True)

    def mark_done(self) -> None:
        self.set_status(Status.done)

    def errors_if_done(self) -> list[Finding]:
        """The validator's errors for the open instruction as it would be once marked done."""
        ins = self._require().model_copy(update={"status": Status.done})
        return [f for f in check_instruction(ins, self.inventory) if f.severity == "error"]

    def cycle_vocabulary(self) -> None:
        names = self.vocabularies()
        i = names.index(self.vocabulary) if self.vocabulary in names else -1
        self.vocabulary = names[(i + 1) % len(names)]
        self.say(f"grounding layer: {self.vocabulary}")

    # --- history --------------------------------------------------------------------------------------

    def undo(self) -> bool:
        if not self.undo_stack:
            self.say("nothing to undo")
            return False
        c = self.undo_stack.pop()
        self.redo_stack.append(c)
        self._restore(c.index, c.before, f"undo: {c.label}")
        return True

    def redo(self) -> bool:
        if not self.redo_stack:
            self.say("nothing to redo")
            return False
        c = self.redo_stack.pop()
        self.undo_stack.append(c)
        self._restore(c.index, c.after, f"redo: {c.label}")
        return True

    def _restore(self, index: int, ins: Instruction, label: str) -> None:
        if index != self.current:
            # undo reaches across instruction switches: show the instruction it changes
            self.current = index
            self.cursor, self.anchor, self.element = 0, None, -1
            if index in self.view:
                self.row = self.view.index(index) if isinstance(self.view, list) else index
            self._notify("open")
        # restoring writes the old state back verbatim (its annotator and timestamp too)
        self.journal.append(index, ins, label)
        self.store.put(index, ins)
        self._findings.pop(index, None)
        self.element = min(self.element, len(edits.elements(ins)) - 1)
        self.message = label
        self._notify("edit")

    # --- saving ---------------------------------------------------------------------------------------

    def save(self) -> None:
        self.store.save()
        self.journal.rotate(self.store.fingerprint())
        self.say(f"saved {len(self.store)} instructions to {self.store.target}")


def _lock(target: Path) -> int:
    """Hold ``<corpus>.lock`` for the session: two annotators on one corpus would interleave one journal.
    The kernel drops the lock when the process dies, even by SIGKILL."""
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
        os.close(fd)
        raise InputError("another annotator has this corpus open", file=str(target),
                         fix="close the other `tage annotate`, or annotate a copy (merge them later)") from None
    return fd


def default_annotator() -> str:
    return os.environ.get("TAGE_ANNOTATOR") or os.environ.get("USER") or _login() or "anonymous"


def _login() -> str | None:
    try:
        return getpass.getuser()
    except Exception:  # no passwd entry in some containers
        return None

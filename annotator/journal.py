"""The append-only journal that makes a crash lose at most the keystroke in flight.

Every edit is written here — one JSON line holding the instruction's whole new state — and fsynced
*before* the screen shows it. Whole states make replay idempotent: replaying a line twice, or a journal
whose edits a save already holds, gives the same corpus.

Layout (``<corpus>.journal``, beside the corpus)::

    {"journal": "tage-annotate/1", "corpus": "...", "fingerprint": "manifest:…", "started": "…"}
    {"seq": 1, "index": 17, "id": "alfred/…", "label": "add task Placing", "instruction": {...}}
    {"saved": "manifest:…", "upto": 1}
    {"seq": 2, ...}

The header's fingerprint names the corpus on disk the edits apply to. A save runs in the background while
the annotator goes on editing, so it covers the edits up to some ``seq``: just before it makes its new corpus
visible (the one rename that commits it) it appends a *save marker* naming the new corpus's fingerprint
and that ``seq``. Afterwards it *rotates* the journal: a fresh one for the new fingerprint that keeps only
the edits made while the save ran (the old one is kept as ``.journal.prev``).

On opening, a journal whose header matches the corpus on disk is replayed whole; one whose header does not
match but holds a marker for it (killed after the commit, before the rotation) replays what came after
that marker's ``seq``; any other (the corpus was rewritten by someone else) is set aside, never replayed
over newer data. A line cut short by a kill (the keystroke in flight) is ignored.

The journal file is created by the first edit, so a session that changes nothing writes nothing.
"""

from __future__ import annotations

import json
import os
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from pydantic import ValidationError

from tage_data.errors import InputError
from tage_data.model import Instruction

FORMAT = "tage-annotate/1"


@dataclass(frozen=True)
class Entry:
    seq: int
    index: int
    id: str
    label: str
    instruction: Instruction


@dataclass
class Replay:
    """What opening found in the journal."""

    entries: list[Entry]  # the edits the corpus on disk does not hold yet, in order
    torn_tail: bool = False  # the last line was cut short (a kill mid-write)
    stale: Path | None = None  # a journal that did not belong to this corpus, moved here


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _write_all(fd: int, data: bytes) -> None:
    # one write() of the whole line: a kill leaves either nothing or a prefix (a torn tail)
    written = os.write(fd, data)
    while written < len(data):
        written += os.write(fd, data[written:])


class Journal:
    def __init__(self, path: Path, corpus: Path, fingerprint: str):
        self.path = Path(path)
        self.corpus = corpus
        self.fingerprint = fingerprint
        self.seq = 0
        self._fd: int | None = None
        self._belongs = False  # the file at ``path`` is this corpus's journal (appending continues it)
        self._torn = False
        self._lock = threading.Lock()  # the UI appends while a save thread marks and rotates

    # --- reading ---------------------------------------------------------------------------------------

    def read(self) -> Replay:
        """The entries of an existing journal that the corpus on disk does not hold yet."""
        if not self.path.exists():
            return Replay([])
        lines = self.path.read_bytes().split(b"\n")
        torn = bool(lines and lines[-1])  # a complete journal ends with a newline
        complete = lines[:-1]
        try:
            header = json.loads(complete[0]) if complete else None
        except json.JSONDecodeError:
            header = None
        if not isinstance(header, dict) or header.get("journal") != FORMAT:
            if not complete:  # empty, or killed while writing the header: nothing was ever journaled
                return Replay([], torn_tail=torn)
            raise InputError("this is not an annotator journal", file=str(self.path),
                             fix="move the file away; the annotator keeps its journal at CORPUS.journal")
        entries: list[Entry] = []
        saved_upto: int | None = 0 if header.get("fingerprint") == self.fingerprint else None
        for lineno, raw in enumerate(complete[1:], 2):
            try:
                d = json.loads(raw)
                if "saved" in d:
                    if d["saved"] == self.fingerprint:
                        saved_upto = max(saved_upto or 0, int(d["upto"]))
                    continue
                # parsed as JSON (not as a dict): the model takes its timestamps as ISO strings only there
                ins = Instruction.model_validate_json(json.dumps(d["instruction"]))
                entries.append(Entry(d["seq"], d["index"], d["id"], d.get("label", ""), ins))
            except (json.JSONDecodeError, KeyError, TypeError, ValueError, ValidationError) as e:
                raise InputError(f"journal line is unreadable ({type(e).__name__})", file=str(self.path), line=lineno,
                                 fix="the journal is append-only; a damaged line means the disk lost data") from None
        if saved_upto is None:
            return Replay([], stale=self._set_aside("stale"))
        self._belongs, self._torn = True, torn
        self.seq = max((e.seq for e in entries), default=0)
        return Replay([e for e in entries if e.seq > saved_upto], torn_tail=torn)

    def _set_aside(self, why: str) -> Path:
        stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S")
        dest = self.path.with_name(f"{self.path.name}.{why}-{stamp}")
        os.replace(self.path, dest)
        return dest

    # --- writing ---------------------------------------------------------------------------------------

    def _ensure_open(self) -> int:
        """The descriptor to append to: the existing journal (a torn tail cut off first) or a fresh one."""
        if self._fd is not None:
            return self._fd
        if self._belongs and self.path.exists():
            if self._torn:
                # drop a torn tail so the next entry starts on a line of its own
                data = self.path.read_bytes()
                with open(self.path, "r+b") as f:
                    f.truncate(data.rfind(b"\n") + 1)
                    os.fsync(f.fileno())
                self._torn = False
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
        else:
            self._fd = self._write_fresh([])
        return self._fd

    def _write_fresh(self, keep: list[bytes]) -> int:
        """A new journal for ``self.fingerprint`` holding the lines ``keep``, swapped in with one rename."""
        tmp = self.path.with_name(self.path.name + ".new")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_APPEND, 0o644)
        header = {"journal": FORMAT, "corpus": str(self.corpus), "fingerprint": self.fingerprint,
                  "started": datetime.now(timezone.utc).isoformat(timespec="seconds")}
        _write_all(fd, b"".join([(json.dumps(header) + "\n").encode(), *keep]))
        os.fsync(fd)
        os.replace(tmp, self.path)
        _fsync_dir(self.path.parent)
        self._belongs = True
        return fd  # the descriptor follows the renamed file

    def append(self, index: int, instruction: Instruction, label: str) -> None:
        """Write one edit and fsync it; returns only when the edit survives a crash."""
        with self._lock:
            fd = self._ensure_open()
            self.seq += 1
            line = json.dumps({"seq": self.seq, "index": index, "id": instruction.id, "label": label,
                               "instruction": json.loads(instruction.model_dump_json(exclude_defaults=True))},
                              ensure_ascii=False)
            _write_all(fd, (line + "\n").encode("utf-8"))
            os.fsync(fd)

    def mark_saved(self, fingerprint: str, upto: int) -> None:
        """Say, durably, that the corpus ``fingerprint`` about to be committed holds every edit up to ``upto``."""
        with self._lock:
            fd = self._ensure_open()
            _write_all(fd, (json.dumps({"saved": fingerprint, "upto": upto}) + "\n").encode())
            os.fsync(fd)

    def rotate(self, fingerprint: str, upto: int) -> None:
        """After a save: keep the old journal as ``.prev`` and continue with a journal for the saved corpus
        that holds only the edits after ``upto`` (made while the save ran); none left, no journal at all."""
        with self._lock:
            self._close()
            self.fingerprint = fingerprint
            if not self.path.exists():
                self._belongs = False
                return
            keep = []
            for raw in self.path.read_bytes().split(b"\n")[1:]:
                if raw.startswith(b'{"seq"'):
                    try:
                        if json.loads(raw)["seq"] > upto:
                            keep.append(raw + b"\n")
                    except (json.JSONDecodeError, KeyError):
                        pass  # a torn tail
            prev = self.path.with_name(self.path.name + ".prev")
            if keep:
                # the edits kept must be in CORPUS.journal at every moment: link the old one aside first
                tmp_prev = prev.with_name(prev.name + ".new")
                try:
                    if tmp_prev.exists():
                        tmp_prev.unlink()
                    os.link(self.path, tmp_prev)
                    os.replace(tmp_prev, prev)
                except OSError:
                    pass  # no hard links here: .prev is only a courtesy
                self._fd = self._write_fresh(keep)
            else:
                os.replace(self.path, prev)
                _fsync_dir(self.path.parent)
                self._belongs = False

    def _close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def close(self) -> None:
        with self._lock:
            self._close()

    def entries(self) -> Iterator[Entry]:  # for tools and tests
        yield from self.read().entries

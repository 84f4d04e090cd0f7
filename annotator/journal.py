"""The append-only journal that makes a crash lose at most the keystroke in flight.

Every edit is written here — one JSON line holding the instruction's whole new state — and fsynced
*before* the screen shows it. Whole states make replay idempotent: replaying a line twice, or a journal
whose edits a save already holds, gives the same corpus.

Layout (``<corpus>.journal``, beside the corpus)::

    {"journal": "tage-annotate/1", "corpus": "...", "fingerprint": "manifest:…", "started": "…"}
    {"seq": 1, "index": 17, "id": "alfred/…", "label": "add task Placing", "instruction": {...}}
    ...

The header's fingerprint names the corpus on disk the edits apply to. Saving writes the corpus atomically
and then *rotates* the journal (the old one becomes ``.journal.prev``, a fresh one records the new
fingerprint). A kill between the two leaves a journal whose fingerprint no longer matches: its edits are
already in the saved corpus, so it is set aside, never replayed over newer data. A line cut short by the
kill (the keystroke in flight) is ignored.
"""

from __future__ import annotations

import json
import os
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

    entries: list[Entry]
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


class Journal:
    def __init__(self, path: Path, corpus: Path, fingerprint: str):
        self.path = Path(path)
        self.corpus = corpus
        self.fingerprint = fingerprint
        self.seq = 0
        self._fd: int | None = None

    # --- reading ---------------------------------------------------------------------------------------

    def read(self) -> Replay:
        """The entries of an existing journal that belongs to the corpus (fingerprint matches)."""
        if not self.path.exists():
            return Replay([])
        lines = self.path.read_bytes().split(b"\n")
        torn = bool(lines and lines[-1])  # a complete journal ends with a newline
        complete = lines[:-1]
        try:
            header = json.loads(complete[0]) if complete else None
        except json.JSONDecodeError:
            header = None
        if not header or header.get("journal") != FORMAT:
            if not complete and not torn:
                return Replay([])
            if not complete:  # killed while writing the header: nothing was ever journaled
                return Replay([], torn_tail=True)
            raise InputError("this is not an annotator journal", file=str(self.path),
                             fix="move the file away; the annotator keeps its journal at CORPUS.journal")
        if header.get("fingerprint") != self.fingerprint:
            return Replay([], stale=self._set_aside("stale"))
        entries: list[Entry] = []
        for lineno, raw in enumerate(complete[1:], 2):
            try:
                d = json.loads(raw)
                entries.append(Entry(d["seq"], d["index"], d["id"], d.get("label", ""),
                                     Instruction.model_validate(d["instruction"])))
            except (json.JSONDecodeError, KeyError, TypeError, ValidationError) as e:
                raise InputError(f"journal line is unreadable ({type(e).__name__})", file=str(self.path), line=lineno,
                                 fix="the journal is append-only; a damaged line means the disk lost data") from None
        self.seq = entries[-1].seq if entries else 0
        return Replay(entries, torn_tail=torn)

    def _set_aside(self, why: str) -> Path:
        stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S")
        dest = self.path.with_name(f"{self.path.name}.{why}-{stamp}")
        os.replace(self.path, dest)
        return dest

    # --- writing ---------------------------------------------------------------------------------------

    def open_for_append(self, keep_existing: bool) -> None:
        """Start appending: keep the replayed journal (its entries are not saved yet) or start a fresh one."""
        if keep_existing and self.path.exists():
            # drop a torn tail so the next entry starts on a line of its own
            data = self.path.read_bytes()
            cut = data.rfind(b"\n") + 1
            if cut < len(data):
                with open(self.path, "r+b") as f:
                    f.truncate(cut)
                    os.fsync(f.fileno())
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND)
            return
        self._start_fresh()

    def _start_fresh(self) -> None:
        tmp = self.path.with_name(self.path.name + ".new")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        header = {"journal": FORMAT, "corpus": str(self.corpus), "fingerprint": self.fingerprint,
                  "started": datetime.now(timezone.utc).isoformat(timespec="seconds")}
        os.write(fd, (json.dumps(header) + "\n").encode())
        os.fsync(fd)
        os.replace(tmp, self.path)
        _fsync_dir(self.path.parent)
        self._fd = fd  # the descriptor follows the renamed file
        self.seq = 0

    def append(self, index: int, instruction: Instruction, label: str) -> None:
        """Write one edit and fsync it; returns only when the edit survives a crash."""
        if self._fd is None:
            raise RuntimeError("journal is not open")
        self.seq += 1
        line = json.dumps({"seq": self.seq, "index": index, "id": instruction.id, "label": label,
                           "instruction": json.loads(instruction.model_dump_json(exclude_defaults=True))},
                          ensure_ascii=False)
        data = (line + "\n").encode("utf-8")
        # one write() of the whole line: a kill leaves either nothing or a prefix (a torn tail)
        written = os.write(self._fd, data)
        while written < len(data):
            written += os.write(self._fd, data[written:])
        os.fsync(self._fd)

    def rotate(self, fingerprint: str) -> None:
        """After a save: keep the old journal as ``.prev`` and start a fresh one for the saved corpus."""
        self.close()
        if self.path.exists():
            os.replace(self.path, self.path.with_name(self.path.name + ".prev"))
        self.fingerprint = fingerprint
        self._start_fresh()

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def entries(self) -> Iterator[Entry]:  # for tools and tests
        yield from self.read().entries

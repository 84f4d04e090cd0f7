"""The corpus being annotated, read lazily so that a 200,000-instruction queue opens at once.

Opening a canonical corpus reads each JSON Lines file as bytes and indexes where its lines start; an
instruction is parsed only when something asks for it (a visible row, the open instruction, a filter).
The status of every line is read with one byte scan (``"status":"..."``), which is all the progress display
needs. Edited instructions live in an overlay until :meth:`CorpusStore.save` writes the whole corpus
atomically.

A release CSV folder (or one release CSV) is analysed row by row with the foundation's ``analyse_row`` and
saved to a canonical corpus folder (``save_to``).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from array import array
from bisect import bisect_right
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from tage_data.atomic import atomic_write
from tage_data.corpus import MANIFEST, Manifest, corpus_files, dump_instruction, parse_line, read_manifest, write_corpus
from tage_data.errors import InputError
from tage_data.model import Instruction, Status

_STATUS = re.compile(rb'"status"\s*:\s*"(todo|in_progress|done|needs_review)"')
_STATUSES = {s.value.encode(): s for s in Status}


@dataclass
class _LineFile:
    path: Path
    data: bytes
    starts: array  # byte offset where each non-blank line starts
    ends: array
    linenos: array  # 1-based physical line of each


def _index_lines(path: Path) -> _LineFile:
    try:
        data = path.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror}", file=str(path)) from None
    starts, ends, linenos = array("q"), array("q"), array("q")
    pos, lineno, n = 0, 0, len(data)
    find = data.find
    while pos < n:
        lineno += 1
        nl = find(b"\n", pos)
        end = n if nl < 0 else nl
        # a line of only whitespace is no record (the foundation's reader skips it too)
        if end > pos and not data[pos:end].isspace():
            starts.append(pos)
            ends.append(end)
            linenos.append(lineno)
        pos = end + 1
    return _LineFile(path, data, starts, ends, linenos)


def journal_path(target: Path) -> Path:
    """The journal lives beside the corpus (not inside: saving swaps the corpus folder)."""
    return target.with_name(target.name + ".journal")


def recover_interrupted_save(target: Path) -> bool:
    """Undo a save killed between its two renames (folder moved to ``.NAME.old``, new one not yet in)."""
    old = target.with_name(f".{target.name}.old")
    if not target.exists() and old.is_dir() and (old / MANIFEST).exists():
        os.replace(old, target)
        return True
    return False


@dataclass
class CorpusStore:
    """Instructions by position; ``get`` parses on demand, ``put`` records an edit."""

    source: Path
    target: Path
    kind: str  # "folder", "jsonl" or "release"
    manifest: Manifest | None = None
    _files: list[_LineFile] = field(default_factory=list)
    _bounds: list[int] = field(default_factory=list)  # first global index of each file
    _release: list[Instruction] | None = None
    _statuses: bytearray = field(default_factory=bytearray)  # Status index per instruction
    _cache: dict[int, Instruction] = field(default_factory=dict)
    overlay: dict[int, Instruction] = field(default_factory=dict)
    dirty: bool = False
    recovered_save: bool = False
    _counts: Counter | None = None
    _versions: dict[int, int] = field(default_factory=dict)

    # --- opening ------------------------------------------------------------------------------------------

    @classmethod
    def open(cls, corpus: Path, save_to: Path | None = None) -> "CorpusStore":
        corpus = Path(corpus)
        recovered = recover_interrupted_save(corpus)
        if save_to is not None:
            recovered |= recover_interrupted_save(Path(save_to))
        if _is_release(corpus):
            if save_to is None:
                raise InputError("a release CSV is annotated into a canonical corpus", file=str(corpus),
                                 fix="add --save-to FOLDER (a new folder; reopen that folder later)")
            save_to = Path(save_to)
            if save_to.exists() and (save_to / MANIFEST).exists():
                # the annotation was saved before: carry on from it rather than from the release
                store = cls._open_canonical(save_to, save_to)
            else:
                store = cls._open_release(corpus, save_to)
        else:
            store = cls._open_canonical(corpus, Path(save_to) if save_to else corpus)
        store.recovered_save = recovered
        return store

    @classmethod
    def _open_canonical(cls, corpus: Path, target: Path) -> "CorpusStore":
        if not corpus.exists():
            raise InputError("no such corpus folder or .jsonl file", file=str(corpus),
                             fix="pass a corpus folder written by tage (e.g. by `tage import`), or a .jsonl file")
        manifest = read_manifest(corpus) if corpus.is_dir() and (corpus / MANIFEST).exists() else None
        if corpus.is_dir() and manifest is None:
            raise InputError("this folder has no manifest.json", file=str(corpus),
                             fix="annotate a corpus folder written by tage, or one .jsonl file")
        kind = "folder" if corpus.is_dir() else "jsonl"
        if target != corpus and target.exists() and kind == "folder" and not (target / MANIFEST).exists():
            raise InputError("--save-to exists and is not a tagE corpus folder", file=str(target),
                             fix="choose a new folder")
        store = cls(source=corpus, target=target, kind=kind, manifest=manifest)
        total = 0
        for path in corpus_files(corpus):
            lf = _index_lines(path)
            store._files.append(lf)
            store._bounds.append(total)
            total += len(lf.starts)
        store._statuses = bytearray(total)
        store._scan_statuses()
        return store

    @classmethod
    def _open_release(cls, corpus: Path, target: Path) -> "CorpusStore":
        from tage_data.codecs.release_csv import CsvProblem, read_release_csv
        from tage_data.release import analyse_row, iter_release

        problems: list[CsvProblem] = []
        if corpus.is_dir():
            rows = [a.instruction for a in iter_release(corpus, problems)]
        else:
            split = corpus.stem if corpus.stem in ("train", "dev", "test") else None
            rows = [analyse_row(r, split).instruction for r in read_release_csv(corpus, problems)]
        errors = [p for p in problems if p.severity == "error"]
        if errors:
            p = errors[0]
            raise InputError(p.message, file=str(p.file), line=p.line, fix=p.fix)
        store = cls(source=corpus, target=target, kind="release", _release=rows)
        order = list(Status)
        store._statuses = bytearray(order.index(i.status) for i in rows)
        return store

    def _scan_statuses(self) -> None:
        """Every line's status from one regex pass over the bytes, without parsing JSON.

        The top-level ``status`` comes before ``provenance`` in the canonical field order, and only
        ``provenance.extra`` can hold arbitrary keys (every other object forbids extras; a key inside a string
        value is escaped, so it never matches). A status match after a ``"provenance"`` key is therefore
        ambiguous, and that one line is parsed instead.
        """
        order = list(Status)
        codes = {k: order.index(v) for k, v in _STATUSES.items()}
        for fi, lf in enumerate(self._files):
            base = self._bounds[fi]
            seen = -1
            for m in _STATUS.finditer(lf.data):
                line = bisect_right(lf.starts, m.start()) - 1
                if line == seen or line < 0:
                    continue  # only the first match of a line can be its top-level status
                seen = line
                if lf.data.rfind(b'"provenance"', lf.starts[line], m.start()) >= 0:
                    self._statuses[base + line] = order.index(self.original(base + line).status)
                else:
                    self._statuses[base + line] = codes[m.group(1)]

    # --- reading -----------------------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self._statuses)

    def _locate(self, i: int) -> tuple[_LineFile, int]:
        fi = bisect_right(self._bounds, i) - 1
        return self._files[fi], i - self._bounds[fi]

    def where(self, i: int) -> str:
        """file:line of instruction ``i`` in the opened corpus (for messages)."""
        if self._release is not None:
            p = self._release[i].provenance
            return f"{p.file}:{p.extra.get('line', p.row)}" if p else f"row {i + 1}"
        lf, j = self._locate(i)
        return f"{lf.path}:{lf.linenos[j]}"

    def original(self, i: int) -> Instruction:
        if self._release is not None:
            return self._release[i]
        ins = self._cache.get(i)
        if ins is None:
            lf, j = self._locate(i)
            ins = parse_line(lf.data[lf.starts[j]:lf.ends[j]], lf.path, lf.linenos[j])
            if len(self._cache) > 4096:
                self._cache.clear()
            self._cache[i] = ins
        return ins

    def get(self, i: int) -> Instruction:
        ins = self.overlay.get(i)
        return ins if ins is not None else self.original(i)

    def version(self, i: int) -> int:
        """Changes every time instruction ``i`` is edited (a cheap key for caches of what it renders)."""
        return self._versions.get(i, 0)

    def status(self, i: int) -> Status:
        return list(Status)[self._statuses[i]]

    def status_counts(self) -> Counter:
        """Instructions per status (counted once on open, then kept up to date by :meth:`put`)."""
        if self._counts is None:
            order = list(Status)
            self._counts = Counter({order[k]: self._statuses.count(k) for k in range(len(order))})
        return self._counts

    def __iter__(self) -> Iterator[Instruction]:
        for i in range(len(self)):
            yield self.get(i)

    # --- editing -----------------------------------------------------------------------------------------

    def put(self, i: int, ins: Instruction) -> None:
        order = list(Status)
        old, new = order[self._statuses[i]], ins.status
        self.overlay[i] = ins
        self._versions[i] = self._versions.get(i, 0) + 1
        self._statuses[i] = order.index(new)
        if self._counts is not None:
            self._counts[old] -= 1
            self._counts[new] += 1
        self.dirty = True

    # --- saving ------------------------------------------------------------------------------------------

    def fingerprint(self) -> str:
        """Identifies the corpus on disk that edits apply to (a journal records it to know it belongs)."""
        return fingerprint_of(self.target) if self.target.exists() else fingerprint_of(self.source)

    def save(self) -> None:
        """Write every instruction to ``target`` atomically (the old corpus stays whole until the swap)."""
        if self.kind == "jsonl" and self.target.suffix == ".jsonl":
            with atomic_write(self.target) as f:
                for ins in self:
                    f.write(dump_instruction(ins))
                    f.write("\n")
        else:
            self._save_folder()
        self.dirty = False

    def _save_folder(self) -> None:
        target = self.target
        if target.exists() and (target.is_file() or (any(target.iterdir()) and not (target / MANIFEST).exists())):
            raise InputError("refusing to replace something that is not a tagE corpus folder", file=str(target),
                             fix="choose a new --save-to folder")
        base = self.manifest
        file_of = None
        if self.kind == "folder" and base is not None:
            # one output file per input file: instruction i stays in the file it was read from
            names, splits, owners = [f.path for f in base.files], [f.split for f in base.files], self._bounds

            def file_of(i: int, _ins: Instruction) -> tuple[str, str | None]:
                k = bisect_right(owners, i) - 1
                return names[k], splits[k]

        extras: list[Path] = []
        if self.kind == "folder" and self.source.is_dir():
            # files that are not instruction files (e.g. an importer's repairs.jsonl) travel with the corpus
            listed = {f.path for f in base.files} | {MANIFEST} if base is not None else {MANIFEST}
            extras = [p for p in sorted(self.source.iterdir())
                      if p.is_file() and p.name not in listed and not p.name.startswith(".")]
        keep = {} if base is None else base.model_dump(
            include={"name", "version", "description", "license", "citation", "homepage"})
        keep.setdefault("name", target.name)
        self.manifest = write_corpus(target, self, file_of=file_of, extra_files=extras, **keep)


def _is_release(path: Path) -> bool:
    if path.is_file():
        return path.suffix.lower() == ".csv"
    if path.is_dir() and not (path / MANIFEST).exists():
        data = path / "data" if (path / "data").is_dir() else path
        return any((data / f"{s}.csv").exists() for s in ("train", "dev", "test"))
    return False


def fingerprint_of(path: Path) -> str:
    """Cheap identity of what is on disk: the manifest's hash (it holds every file's sha256), else sizes and
    modification times."""
    path = Path(path)
    if path.is_dir() and (path / MANIFEST).exists():
        return "manifest:" + hashlib.sha256((path / MANIFEST).read_bytes()).hexdigest()
    files = sorted(path.rglob("*.csv")) if path.is_dir() else [path]
    h = hashlib.sha256()
    for f in files:
        st = f.stat()
        h.update(json.dumps([str(f.name), st.st_size, st.st_mtime_ns]).encode())
    return "stat:" + h.hexdigest()

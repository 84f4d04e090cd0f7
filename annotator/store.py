"""The corpus being annotated, read lazily so that a 200,000-instruction queue opens at once.

Opening a canonical corpus reads each JSON Lines file as bytes and indexes where its lines start; an
instruction is parsed only when something asks for it (a visible row, the open instruction, a filter).
The status of every line is read with one byte scan (``"status":"..."``), which is all the progress display
needs. Edited instructions live in an overlay; :mod:`annotator.saving` writes only the files they touch.

The store also knows the corpus's current *layout* (its :class:`Segment` list, one per file the manifest
lists), which saving changes: a file holding an edited instruction is rewritten as shards of about 1 MB
(``train/0000000-<sha>.jsonl``), so the next save rewrites only the shard an edit falls in.

A release CSV folder (or one release CSV) is analysed row by row with the foundation's ``analyse_row`` and
saved to a canonical corpus folder (``save_to``).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from array import array
from bisect import bisect_left, bisect_right
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from tage_data.corpus import MANIFEST, Manifest, corpus_files, dump_instruction, iter_lines, parse_line, read_manifest
from tage_data.errors import InputError
from tage_data.model import Instruction, Status

_STATUS = re.compile(rb'"status"\s*:\s*"(todo|in_progress|done|needs_review)"')
_STATUSES = {s.value.encode(): s for s in Status}
_ORDER = list(Status)


@dataclass
class _LineFile:
    path: Path
    data: bytes
    starts: array  # byte offset where each non-blank line starts
    ends: array
    linenos: array  # 1-based physical line of each
    contiguous: bool = True  # no blank lines: a run of lines is one slice of ``data``


@dataclass(frozen=True)
class Segment:
    """One file of the corpus as the manifest lists it: instructions ``base .. base + count - 1``."""

    name: str  # path inside the corpus folder (the manifest's ``path``)
    split: str | None
    sha256: str | None
    base: int
    count: int
    written: bool = False  # written by this session: line k holds instruction base + k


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
    return _LineFile(path, data, starts, ends, linenos, contiguous=len(starts) == lineno)


def journal_path(target: Path) -> Path:
    """The journal lives beside the corpus (not inside: a first save builds the folder beside it and swaps)."""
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

    source: Path  # where the instructions were read from
    target: Path  # where saving writes
    kind: str  # "folder", "jsonl" or "release"
    manifest: Manifest | None = None
    segments: list[Segment] = field(default_factory=list)  # the layout on disk now (source, then target)
    _files: list[_LineFile] = field(default_factory=list)  # the files as read on opening
    _bounds: list[int] = field(default_factory=list)  # first global index of each file
    _release: list[Instruction] | None = None
    _statuses: bytearray = field(default_factory=bytearray)  # Status index per instruction
    _cache: dict[int, Instruction] = field(default_factory=dict)
    overlay: dict[int, Instruction] = field(default_factory=dict)
    unsaved: dict[int, int] = field(default_factory=dict)  # edited since the last save -> version then
    recovered_save: bool = False
    _counts: Counter | None = None
    _versions: dict[int, int] = field(default_factory=dict)

    def __repr__(self) -> str:  # the default would print every byte of the corpus
        return f"CorpusStore({self.kind} {self.source}, {len(self):,} instructions, {len(self.unsaved)} unsaved)"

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
        elif save_to is not None and Path(save_to) != corpus and (Path(save_to) / MANIFEST).exists():
            # saved there before: carry on from that annotation, not from the untouched source
            store = cls._open_canonical(Path(save_to), Path(save_to))
            _check_same_size(corpus, store)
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
        if target != corpus and target.exists() and not (target / MANIFEST).exists() and not (
                kind == "jsonl" and target.suffix == ".jsonl"):
            raise InputError("--save-to exists and is not a tagE corpus folder", file=str(target),
                             fix="choose a new folder")
        store = cls(source=corpus, target=target, kind=kind, manifest=manifest)
        total = 0
        listed = manifest.files if manifest is not None else [None]
        for path, entry in zip(corpus_files(corpus), listed):
            lf = _index_lines(path)
            store._files.append(lf)
            store._bounds.append(total)
            name = entry.path if entry is not None else path.name
            store.segments.append(Segment(name, entry.split if entry else None, entry.sha256 if entry else None,
                                          total, len(lf.starts)))
            total += len(lf.starts)
        store._statuses = bytearray(total)
        store._scan_statuses()
        return store

    @classmethod
    def _open_release(cls, corpus: Path, target: Path) -> "CorpusStore":
        from tage_data.codecs.release_csv import CsvProblem, read_release_csv
        from tage_data.converters.release import analyse_row, iter_release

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
        store._statuses = bytearray(_ORDER.index(i.status) for i in rows)
        # one segment per run of a split (the release is read train, dev, test): each becomes its own files
        start = 0
        for i in range(1, len(rows) + 1):
            if i == len(rows) or rows[i].split != rows[start].split:
                split = rows[start].split
                store.segments.append(Segment(f"{split or 'instructions'}.jsonl", split, None, start, i - start))
                start = i
        return store

    def _scan_statuses(self) -> None:
        """Every line's status from one regex pass over the bytes, without parsing JSON.

        The top-level ``status`` comes before ``provenance`` in the canonical field order, and only
        ``provenance.extra`` can hold arbitrary keys (every other object forbids extras; a key inside a string
        value is escaped, so it never matches). A status match after a ``"provenance"`` key is therefore
        ambiguous, and that one line is parsed instead.
        """
        codes = {k: _ORDER.index(v) for k, v in _STATUSES.items()}
        for fi, lf in enumerate(self._files):
            base = self._bounds[fi]
            seen = -1
            for m in _STATUS.finditer(lf.data):
                line = bisect_right(lf.starts, m.start()) - 1
                if line == seen or line < 0:
                    continue  # only the first match of a line can be its top-level status
                seen = line
                if lf.data.rfind(b'"provenance"', lf.starts[line], m.start()) >= 0:
                    self._statuses[base + line] = _ORDER.index(self.original(base + line).status)
                else:
                    self._statuses[base + line] = codes[m.group(1)]

    # --- reading -----------------------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self._statuses)

    def _locate(self, i: int) -> tuple[_LineFile, int]:
        fi = bisect_right(self._bounds, i) - 1
        return self._files[fi], i - self._bounds[fi]

    def segment_of(self, i: int) -> Segment:
        k = bisect_right([s.base for s in self.segments], i) - 1
        return self.segments[k]

    def where(self, i: int) -> str:
        """file:line of instruction ``i`` on disk now (for messages)."""
        if self._release is not None and self.source != self.target:
            p = self._release[i].provenance
            return f"{p.file}:{p.extra.get('line', p.row)}" if p else f"row {i + 1}"
        seg = self.segment_of(i)
        if seg.written:
            line = i - seg.base + 1
        else:
            lf, j = self._locate(i)
            line = lf.linenos[j]
        path = self.source if self.kind == "jsonl" else self.source / seg.name
        return f"{path}:{line}"

    def original_line(self, i: int) -> bytes:
        """Instruction ``i`` as it was read (the bytes of its line), for saving what was not edited."""
        if self._release is not None:
            return dump_instruction(self._release[i]).encode("utf-8")
        lf, j = self._locate(i)
        return lf.data[lf.starts[j]:lf.ends[j]]

    def original_parts(self, a: int, b: int) -> list[bytes | memoryview]:
        """Instructions ``a .. b - 1`` as read, one per line with a newline after each: views into the bytes
        read on opening where the lines are contiguous (nothing copied), else one line at a time."""
        if self._release is not None:
            return [self.original_line(i) + b"\n" for i in range(a, b)]
        out: list[bytes | memoryview] = []
        while a < b:
            fi = bisect_right(self._bounds, a) - 1
            lf, j0 = self._files[fi], a - self._bounds[fi]
            stop = min(b, self._bounds[fi] + len(lf.starts))
            j1 = stop - self._bounds[fi]
            if lf.contiguous:
                end = lf.ends[j1 - 1]
                if end < len(lf.data):  # the newline after the last line is in the file: take it along
                    out.append(memoryview(lf.data)[lf.starts[j0]:end + 1])
                else:
                    out += [memoryview(lf.data)[lf.starts[j0]:end], b"\n"]
            else:
                out.extend(lf.data[lf.starts[j]:lf.ends[j]] + b"\n" for j in range(j0, j1))
            a = stop
        return out

    def file_as_read(self, seg: Segment) -> _LineFile | None:
        """The file read on opening that ``seg`` still is (same instructions, not rewritten since), if any."""
        if self._release is not None or seg.written:
            return None
        fi = bisect_right(self._bounds, seg.base) - 1
        if fi < 0 or self._bounds[fi] != seg.base or len(self._files[fi].starts) != seg.count:
            return None
        return self._files[fi]

    def shard_cuts(self, seg: Segment, shard_bytes: int) -> list[int]:
        """Global indices where the shards of a rewritten ``seg`` start: each about ``shard_bytes`` of the file
        as read (a release, or a shard this session wrote, stays one piece)."""
        cuts = [seg.base]
        if self._release is not None or seg.written or seg.count == 0:
            return cuts
        lf, j0 = self._locate(seg.base)
        j_end, j = j0 + seg.count, j0
        while True:
            j = bisect_left(lf.starts, lf.starts[j] + shard_bytes, j + 1, j_end)
            if j >= j_end:
                return cuts
            cuts.append(seg.base + j - j0)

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
        return _ORDER[self._statuses[i]]

    def status_counts(self) -> Counter:
        """Instructions per status (counted once on open, then kept up to date by :meth:`put`)."""
        if self._counts is None:
            self._counts = Counter({_ORDER[k]: self._statuses.count(k) for k in range(len(_ORDER))})
        return self._counts

    def __iter__(self) -> Iterator[Instruction]:
        for i in range(len(self)):
            yield self.get(i)

    def raw_matches(self, pattern: re.Pattern) -> set[int] | None:
        """Instructions whose line (as read) matches ``pattern`` somewhere, found by one regex pass over the
        bytes; None for a release (nothing to scan). A prefilter: callers check each candidate properly."""
        if self._release is not None:
            return None
        out: set[int] = set()
        for fi, lf in enumerate(self._files):
            base = self._bounds[fi]
            for m in pattern.finditer(lf.data):
                j = bisect_right(lf.starts, m.start()) - 1
                if j >= 0 and m.start() < lf.ends[j]:
                    out.add(base + j)
        return out

    # --- editing -----------------------------------------------------------------------------------------

    def put(self, i: int, ins: Instruction) -> None:
        old, new = _ORDER[self._statuses[i]], ins.status
        self.overlay[i] = ins
        self._versions[i] = self._versions.get(i, 0) + 1
        self.unsaved[i] = self._versions[i]
        self._statuses[i] = _ORDER.index(new)
        if self._counts is not None:
            self._counts[old] -= 1
            self._counts[new] += 1

    @property
    def dirty(self) -> bool:
        return bool(self.unsaved)

    # --- saving (see annotator.saving) --------------------------------------------------------------------

    def fingerprint(self) -> str:
        """Identifies the corpus on disk that edits apply to (a journal records it to know it belongs)."""
        return fingerprint_of(self.target) if self.target.exists() else fingerprint_of(self.source)

    def saved(self, segments: list[Segment], manifest: Manifest | None, versions: dict[int, int]) -> None:
        """A save finished: the corpus now lives at ``target`` with this layout; edits it holds are clean
        (an edit made while it ran keeps its newer version and stays unsaved)."""
        self.segments, self.manifest, self.source = segments, manifest, self.target
        if self.kind == "jsonl" and self.target.suffix != ".jsonl":
            self.kind = "folder"
        for i, v in versions.items():
            if self.unsaved.get(i) == v:
                del self.unsaved[i]


def _check_same_size(source: Path, store: CorpusStore) -> None:
    try:
        files = corpus_files(source)
    except InputError:
        return
    m = read_manifest(source) if source.is_dir() and (source / MANIFEST).exists() else None
    n = sum(f.instructions for f in m.files) if m else sum(1 for p in files for _ in iter_lines(p))
    if n != len(store):
        raise InputError(f"--save-to already holds a corpus of {len(store)} instructions, not this one's {n}",
                         file=str(store.target), fix="choose a new --save-to folder, or open that folder itself")


def _is_release(path: Path) -> bool:
    if path.is_file():
        return path.suffix.lower() == ".csv"
    if path.is_dir() and not (path / MANIFEST).exists():
        data = path / "data" if (path / "data").is_dir() else path
        return any((data / f"{s}.csv").exists() for s in ("train", "dev", "test"))
    return False


def stat_fingerprint(files: list[tuple[str, os.stat_result]]) -> str:
    h = hashlib.sha256()
    for name, st in files:
        h.update(json.dumps([name, st.st_size, st.st_mtime_ns]).encode())
    return "stat:" + h.hexdigest()


def manifest_fingerprint(manifest_bytes: bytes) -> str:
    return "manifest:" + hashlib.sha256(manifest_bytes).hexdigest()


def fingerprint_of(path: Path) -> str:
    """Cheap identity of what is on disk: the manifest's hash (it holds every file's sha256), else sizes and
    modification times."""
    path = Path(path)
    if path.is_dir() and (path / MANIFEST).exists():
        return manifest_fingerprint((path / MANIFEST).read_bytes())
    files = sorted(path.rglob("*.csv")) if path.is_dir() else [path]
    return stat_fingerprint([(f.name, f.stat()) for f in files])

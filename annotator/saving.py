"""Saving: what an edit costs on disk is the shard it falls in, not the corpus.

:meth:`SaveJob.run` is safe to call from a worker thread while the annotator goes on editing: it reads only
what :func:`begin` copied (the edits, the layout) and the store's bytes as read on opening, which never
change. The corpus format stays the foundation's: a folder with ``manifest.json`` listing JSON Lines
files, several of them per split (``tage_data.corpus`` reads them in manifest order).

* **A folder saved in place** (the usual case): every file that holds an edited instruction is rewritten
  as shards of about :data:`SHARD_BYTES` under content-addressed names (``train/0000000-<sha12>.jsonl``),
  written to temporary names, fsynced and renamed; then the journal gets its save marker and the new
  ``manifest.json`` is renamed in — the one step that commits the save. Files the new manifest no longer
  lists are deleted afterwards. A kill before the commit leaves the old corpus whole (the shards it wrote
  are unlisted leftovers, removed on the next start); after it, the new one.
* **A first save to another folder** (``--save-to``, a release CSV, a ``.jsonl`` saved as a folder) builds
  the whole folder beside the target and swaps it in (``tage_data.atomic.atomic_directory``); files not
  edited are copied byte for byte.
* **A single .jsonl file** is rewritten whole, unchanged lines copied as bytes, and renamed over.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import threading
import time
from bisect import bisect_right
from dataclasses import dataclass, field
from pathlib import Path

from tage_data.atomic import atomic_directory, atomic_write
from tage_data.corpus import MANIFEST, CorpusFile, Manifest, dump_instruction, inventory_hashes
from tage_data.errors import InputError
from tage_data.model import Instruction

from .journal import Journal, _fsync_dir
from .store import CorpusStore, Segment, manifest_fingerprint, stat_fingerprint

SHARD_BYTES = 1 << 20  # about 1 MB a shard: one edit rewrites ~4,000 short instructions, not the corpus
SHARD_NAME = re.compile(r"^(?P<group>.+)/(?P<ord>\d{7})-[0-9a-f]{12}\.jsonl$")
_VOCABULARY = re.compile(rb'"vocabulary"\s*:\s*"((?:[^"\\]|\\.)*)"')


@dataclass
class SaveResult:
    segments: list[Segment]
    manifest: Manifest | None
    versions: dict[int, int]
    files_written: int
    bytes_written: int
    seconds: float
    changed: bool  # False when the corpus on disk already was what the save would write


@dataclass
class SaveJob:
    store: CorpusStore
    journal: Journal
    contents: dict[int, Instruction]  # every edited instruction, as of begin()
    versions: dict[int, int]  # the unsaved edits this save covers
    upto: int  # the journal's last seq when the save began
    segments: tuple[Segment, ...]
    touched: frozenset[int]  # positions in ``segments`` of the files to rewrite
    vocabularies: frozenset[str]
    progress: tuple[int, int] = (0, 1)  # (steps done, steps) for the screen
    done: threading.Event = field(default_factory=threading.Event)
    _written: int = 0
    _bytes: int = 0

    def __repr__(self) -> str:  # Textual names a worker by its work's repr: keep it from printing the corpus
        return f"SaveJob({self.target}, {len(self.versions)} changes, {self.progress[0]}/{self.progress[1]})"

    # --- the plan --------------------------------------------------------------------------------------

    @property
    def source(self) -> Path:
        return self.store.source

    @property
    def target(self) -> Path:
        return self.store.target

    def run(self) -> SaveResult:
        """Write the save (from any thread) and return what the store needs to know about it."""
        t0 = time.perf_counter()
        try:
            if self.store.kind == "jsonl" and self.target.suffix == ".jsonl":
                segments, manifest, changed = self._save_jsonl()
            elif self.target == self.source and (self.target / MANIFEST).exists():
                try:
                    segments, manifest, changed = self._save_in_place()
                except PermissionError:
                    # a read-only corpus folder (its parent may be writable): built beside it and swapped
                    # in, which keeps its mode
                    self._written = self._bytes = 0
                    segments, manifest, changed = self._save_new_folder()
            else:
                segments, manifest, changed = self._save_new_folder()
        finally:
            self.done.set()
        return SaveResult(segments, manifest, self.versions, self._written, self._bytes,
                          time.perf_counter() - t0, changed)

    def _step(self) -> None:
        done, total = self.progress
        self.progress = (done + 1, total)

    # --- building shards ----------------------------------------------------------------------------------

    def _content(self, a: int, b: int) -> list[bytes]:
        """Instructions ``a .. b - 1`` as parts of one file: edited ones dumped, runs of the others sliced from
        the bytes as read (no copy of the whole is made: the parts are hashed and written as they are)."""
        out, pos = [], a
        for i in sorted(i for i in self.contents if a <= i < b):
            if i > pos:
                out += self.store.original_parts(pos, i)
            out.append(dump_instruction(self.contents[i]).encode("utf-8") + b"\n")
            pos = i + 1
        if pos < b:
            out += self.store.original_parts(pos, b)
        return out

    def _shards(self, seg: Segment) -> list[tuple[Segment, list[bytes]]]:
        """``seg`` rewritten: one or more shards (Segment + parts) under content-addressed names."""
        m = SHARD_NAME.match(seg.name)
        if m:
            group, first = m["group"], int(m["ord"])
        else:
            group, first = (seg.name[:-6] if seg.name.endswith(".jsonl") else seg.name), 0
        cuts = self.store.shard_cuts(seg, SHARD_BYTES) + [seg.base + seg.count]
        out = []
        for a, b in zip(cuts, cuts[1:]):
            parts = self._content(a, b)
            h = hashlib.sha256()
            for part in parts:
                h.update(part)
            sha = h.hexdigest()
            name = f"{group}/{first + a - seg.base:07d}-{sha[:12]}.jsonl"
            out.append((Segment(name, seg.split, sha, a, b - a, written=True), parts))
        return out

    def _write_files(self, folder: Path, files: list[tuple[str, list[bytes]]]) -> None:
        """Write files under ``folder``: each to a temporary name, all fsynced, then renamed into place (a
        failure removes the temporary files; what was renamed is not listed yet, so it is harmless)."""
        pending: list[tuple[int, Path, Path]] = []
        try:
            for name, parts in files:
                path = folder / name
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
                pending.append((os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644), tmp, path))
                self._bytes += _write_parts(pending[-1][0], parts)
                self._written += 1
                self._step()
            for fd, _, _ in pending:
                os.fsync(fd)
        except BaseException:
            for _, tmp, _ in pending:
                _unlink_quietly(tmp)
            raise
        finally:
            for fd, _, _ in pending:
                os.close(fd)
        for _, tmp, path in pending:
            os.replace(tmp, path)
        for parent in {path.parent for _, _, path in pending}:
            _fsync_dir(parent)

    def _manifest(self, segments: list[Segment]) -> tuple[Manifest, bytes]:
        base = self.store.manifest
        keep = {} if base is None else base.model_dump(
            include={"name", "version", "description", "license", "citation", "homepage"})
        keep.setdefault("name", self.target.name)
        files = [CorpusFile(path=s.name, sha256=s.sha256, instructions=s.count, split=s.split) for s in segments]
        manifest = Manifest(files=files, vocabularies=sorted(self.vocabularies), inventories=inventory_hashes(), **keep)
        return manifest, (manifest.model_dump_json(indent=2) + "\n").encode("utf-8")

    def _rewrite(self) -> tuple[list[Segment], list[tuple[str, list[bytes]]]]:
        """The new layout and the files to write for it (touched segments only)."""
        segments, files = [], []
        for k, seg in enumerate(self.segments):
            if k not in self.touched:
                segments.append(seg)
                continue
            shards = self._shards(seg)
            if len(shards) == 1 and shards[0][0].sha256 == seg.sha256:
                segments.append(seg)  # every edit in it was undone: the file on disk is already right
                continue
            for s, data in shards:
                segments.append(s)
                files.append((s.name, data))
        return segments, files

    # --- the three ways to save ---------------------------------------------------------------------------

    def _save_in_place(self) -> tuple[list[Segment], Manifest, bool]:
        segments, files = self._rewrite()
        self.progress = (0, len(files) + 1)
        self._write_files(self.target, files)
        manifest, data = self._manifest(segments)
        path = self.target / MANIFEST
        if path.read_bytes() == data:
            self.journal.rotate(manifest_fingerprint(data), self.upto)
            return segments, manifest, False
        fingerprint = manifest_fingerprint(data)
        self.journal.mark_saved(fingerprint, self.upto)
        _commit_manifest(path, data)
        self._written += 1
        self._step()
        listed = {s.name for s in segments}
        for old in self.segments:
            if old.name not in listed:
                _unlink_quietly(self.target / old.name)
        self.journal.rotate(fingerprint, self.upto)
        return segments, manifest, True

    def _save_new_folder(self) -> tuple[list[Segment], Manifest, bool]:
        target = self.target
        if target.exists() and (target.is_file() or (any(target.iterdir()) and not (target / MANIFEST).exists())):
            raise InputError("refusing to replace something that is not a tagE corpus folder", file=str(target),
                             fix="choose a new --save-to folder")
        segments, files = [], []
        for k, seg in enumerate(self.segments):
            as_read = self.store.file_as_read(seg)
            if k in self.touched or as_read is None:
                for s, data in self._shards(seg):
                    segments.append(s)
                    files.append((s.name, data))
            else:  # a file nobody edited: copied as it is
                data = as_read.data
                sha = hashlib.sha256(data).hexdigest()
                name = seg.name if self.store.kind == "folder" else Path(seg.name).name
                segments.append(Segment(name, seg.split, sha, seg.base, seg.count, written=seg.written))
                files.append((name, [data]))
        extras: list[Path] = []
        if self.store.kind == "folder" and self.source.is_dir():
            # files that are not instruction files (e.g. an importer's repairs.jsonl) travel with the corpus
            listed = {s.name for s in self.segments} | {MANIFEST}
            extras = [p for p in sorted(self.source.iterdir())
                      if p.is_file() and p.name not in listed and not p.name.startswith(".")]
        self.progress = (0, len(files) + len(extras) + 1)
        with atomic_directory(target) as tmp:
            self._write_files(tmp, files + [(p.name, [p.read_bytes()]) for p in extras])
            manifest, data = self._manifest(segments)
            (tmp / MANIFEST).write_bytes(data)
            fingerprint = manifest_fingerprint(data)
            self.journal.mark_saved(fingerprint, self.upto)
        self._step()
        self.journal.rotate(fingerprint, self.upto)
        return segments, manifest, True

    def _save_jsonl(self) -> tuple[list[Segment], None, bool]:
        n = len(self.store)
        self.progress = (0, 1)
        target = self.target
        tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            size = _write_parts(fd, self._content(0, n))
            os.fsync(fd)
            st = os.fstat(fd)  # a rename keeps size and mtime: this is the saved file's fingerprint
        finally:
            os.close(fd)
        fingerprint = stat_fingerprint([(target.name, st)])
        self.journal.mark_saved(fingerprint, self.upto)
        os.replace(tmp, target)
        _fsync_dir(target.parent)
        self._written, self._bytes = 1, size
        self._step()
        self.journal.rotate(fingerprint, self.upto)
        return [Segment(target.name, None, None, 0, n, written=True)], None, True


def begin(store: CorpusStore, journal: Journal) -> SaveJob | None:
    """Plan a save of everything edited so far (None when nothing is unsaved). Call on the UI thread; run the
    job anywhere."""
    if not store.unsaved:
        return None
    bases = [s.base for s in store.segments]
    of = lambda i: bisect_right(bases, i) - 1  # noqa: E731
    if store.kind == "jsonl" or store.kind == "release" and store.source != store.target:
        rewrite = frozenset(range(len(store.segments)))  # one file, or a release: no bytes to copy
    else:
        rewrite = frozenset(of(i) for i in store.unsaved)
    # every edit, not only those of the files to rewrite: a folder rebuilt whole (a read-only one) rewrites
    # the shards of earlier saves too, which hold edits of their own
    contents = dict(store.overlay)
    return SaveJob(store=store, journal=journal, contents=contents, versions=dict(store.unsaved),
                   upto=journal.seq, segments=tuple(store.segments), touched=rewrite,
                   vocabularies=frozenset(_vocabularies(store, contents)))


def _vocabularies(store: CorpusStore, contents: dict[int, Instruction]) -> set[str]:
    out = {g.vocabulary for ins in contents.values() for g in ins.grounding}
    if store.manifest is not None:
        return out | set(store.manifest.vocabularies)
    if store._release is not None:
        return out | {g.vocabulary for ins in store._release for g in ins.grounding}
    for lf in store._files:  # a bare .jsonl has no manifest to say: scan its bytes
        out |= {m.group(1).decode("utf-8", "replace") for m in _VOCABULARY.finditer(lf.data)}
    return out


def _write_parts(fd: int, parts: list[bytes]) -> int:
    """Write every part (bytes or a view into the corpus as read) to ``fd``; returns the bytes written."""
    total = 0
    for part in parts:
        view, n = memoryview(part), 0
        while n < len(view):
            n += os.write(fd, view[n:n + (8 << 20)])
        total += n
    return total


def _commit_manifest(path: Path, data: bytes) -> None:
    """The one rename that makes a save visible."""
    with atomic_write(path, "wb") as f:
        f.write(data)


def _unlink_quietly(path: Path) -> None:
    try:
        path.unlink()
    except FileNotFoundError:
        pass


# --- after a kill ------------------------------------------------------------------------------------------

def remove_leftovers(target: Path) -> list[Path]:
    """What a killed save left behind (shards and temporary files the manifest does not list, a half-built
    folder beside the corpus), removed. Only called while holding the corpus's lock."""
    from tage_data.corpus import read_manifest

    removed: list[Path] = []
    target = Path(target)
    for p in target.parent.glob(f".{target.name}.*.tmp"):  # atomic_directory's and our own temporary names
        removed.append(p)
        if p.is_dir():
            shutil.rmtree(p, ignore_errors=True)
        else:
            _unlink_quietly(p)
    if not (target.is_dir() and (target / MANIFEST).exists()):
        return removed
    listed = {f.path for f in read_manifest(target).files}
    sharded = {m["group"] for name in listed if (m := SHARD_NAME.match(name))}
    # shards a save wrote for a file (train.jsonl -> train/...) or for a shard's group, not yet listed
    for group in sharded | {name[:-6] for name in listed if name.endswith(".jsonl")}:
        folder = target / group
        for p in folder.iterdir() if folder.is_dir() else ():
            rel = f"{group}/{p.name}"
            if p.is_file() and rel not in listed and (SHARD_NAME.match(rel) or
                                                       (p.name.startswith(".") and p.name.endswith(".tmp"))):
                removed.append(p)
                _unlink_quietly(p)
        if folder.is_dir() and group not in sharded and not any(folder.iterdir()):
            folder.rmdir()
    for group in sharded:
        old = target / f"{group}.jsonl"  # the file its shards replaced, when the kill came before deleting it
        if f"{group}.jsonl" not in listed and old.is_file():
            removed.append(old)
            _unlink_quietly(old)
    for p in target.glob(f".{MANIFEST}.*.tmp"):
        removed.append(p)
        _unlink_quietly(p)
    return removed

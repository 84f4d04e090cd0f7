"""The canonical corpus format: a folder with ``manifest.json`` and JSON Lines files, one instruction a line.

Reading streams (memory stays flat in corpus size; a line is at most :data:`MAX_LINE_BYTES`); writing goes
through the output guard (:mod:`tage_data.output_guard`): the whole folder is built beside the target and swapped
in, so a failure never leaves half a corpus over a good one, and an input, a folder that is not a corpus or a full
corpus about to become an empty one is never replaced. A single ``.jsonl`` file (no manifest) is read as a
corpus too.
"""

from __future__ import annotations

import hashlib
import os
import re
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from . import __version__
from .atomic import atomic_write, recover_directory
from .errors import InputError
from .input_files import MAX_LINE_BYTES, check_path, line_too_long, regular_file
from .jsonfile import strip_bom
from .model import Instruction, reject_repeated_keys
from .names import RULE, name_problem
from .output_guard import OutputKind, guarded_output, note_read
from .splitfiles import SplitWriter, split_stem

MANIFEST = "manifest.json"
FORMAT = "tage-corpus/1"


class CorpusFile(BaseModel):
    model_config = ConfigDict(extra="forbid")
    path: str
    sha256: str
    instructions: int
    split: str | None = None


class Manifest(BaseModel):
    model_config = ConfigDict(extra="forbid")
    format: str = FORMAT
    name: str
    version: str = "1"
    description: str = ""
    license: str | None = None
    citation: str | None = None
    homepage: str | None = None
    inventories: dict[str, str] = Field(default_factory=dict)  # inventory file -> sha256
    vocabularies: list[str] = Field(default_factory=list)  # name@version of every grounding layer used
    files: list[CorpusFile] = Field(default_factory=list)
    created_by: str = f"tage {__version__}"


@dataclass(frozen=True)
class Record:
    """An instruction with where it was read from (1-based physical line)."""

    instruction: Instruction
    file: Path
    line: int


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


MAX_MANIFEST_BYTES = 64 << 20  # a manifest lists files: a million entries fit


def read_manifest(folder: Path) -> Manifest:
    path = Path(folder) / MANIFEST
    if not os.path.lexists(path):
        raise InputError("no manifest.json in this folder", file=str(folder),
                         fix="point at a corpus folder written by tage, or at a .jsonl file")
    regular_file(path, "manifest", max_bytes=MAX_MANIFEST_BYTES)
    try:
        return Manifest.model_validate_json(path.read_bytes())
    except OSError as e:
        raise InputError(f"cannot read the manifest: {e.strerror or e}", file=str(path)) from None
    except ValidationError as e:
        raise InputError(f"invalid manifest: {_first_error(e)}", file=str(path),
                         fix="re-save the corpus with tage, or correct manifest.json") from None


def member_problem(folder: Path, name: str) -> str | None:
    """Why a file a manifest lists cannot be read as a member of ``folder``, or None: it must be a relative path of
    plain names (names.py's rule, each part; the annotator keeps shards in one subfolder per split) that, links
    followed, stays inside the folder."""
    parts = name.split("/")
    for part in parts:
        if (problem := name_problem(part)) is not None:
            return f"{problem}" if len(parts) == 1 else f"its part {part!r}: {problem}"
    root = os.path.realpath(folder)
    if not os.path.realpath(Path(folder) / name).startswith(root + os.sep):
        return f"it is a link to {os.path.realpath(Path(folder) / name)}, outside the corpus folder"
    return None


def corpus_files(path: Path) -> list[Path]:
    """The JSON Lines files of a corpus folder (in manifest order) or the single file given. A manifest entry
    that would read outside the folder is refused, never opened."""
    path = Path(path)
    recover_directory(path)
    check_path(path, fix="pass a corpus folder written by tage, or a .jsonl file")
    if path.is_dir():
        if os.path.lexists(path / MANIFEST):
            files = []
            for f in read_manifest(path).files:
                if (problem := member_problem(path, f.path)) is not None:
                    raise InputError(f"the manifest lists {f.path!r}, which is not a file of this folder: {problem}",
                                     file=str(path / MANIFEST), fix=f"list the corpus's own files by names of {RULE}")
                files.append(path / f.path)
        else:
            files = sorted(path.glob("*.jsonl"))
            if not files:
                raise InputError("folder holds no manifest.json and no .jsonl files", file=str(path),
                                 fix="pass a corpus folder written by tage, or a .jsonl file")
    else:
        files = [path]
    for f in files:
        note_read(f)
    return files


def _first_error(e: ValidationError) -> str:
    err = e.errors()[0]
    loc = ".".join(str(x) for x in err["loc"])
    return f"{loc}: {err['msg']}" if loc else err["msg"]


_LINE_IN_RECORD = re.compile(r" at line \d+ column")


def parse_line(line: str | bytes, file: Path | str, lineno: int) -> Instruction:
    """One canonical record; an invalid one (types, a key repeated in an object, ...) is an :class:`InputError`
    naming the file and line."""
    line = line.rstrip()  # with its newline, pydantic would place a syntax error at "line 2 column 0"
    try:
        ins = Instruction.model_validate_json(line)
    except ValidationError as e:
        what = _LINE_IN_RECORD.sub(" at column", _first_error(e))  # the record is one line: its column is the file's
        raise InputError(f"not a valid instruction: {what}", file=str(file), line=lineno,
                         fix="see the format specification in README.md, or run `tage validate` for every problem") from None
    reject_repeated_keys(line, ins, file=str(file), line=lineno)
    return ins


def iter_lines(file: Path, limit: int = MAX_LINE_BYTES) -> Iterator[tuple[int, bytes]]:
    """(1-based line number, line) for every non-blank line of a JSON Lines file. The file must be a regular file
    (a device such as /dev/zero never ends), and a line longer than ``limit`` bytes is refused with its line."""
    regular_file(file, "JSON Lines file")
    try:
        fh = open(file, "rb")
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror}", file=str(file)) from None
    with fh:
        lineno = 0
        while True:
            try:
                line = fh.readline(limit + 1)
            except OSError as e:
                raise InputError(f"cannot read: {e.strerror}", file=str(file), line=lineno + 1) from None
            if not line:
                return
            lineno += 1
            if len(line) > limit and not line.endswith(b"\n"):  # readline stops at limit + 1 bytes
                raise line_too_long(file, lineno, limit)
            if lineno == 1:
                line = strip_bom(line)  # RFC 8259 lets a reader ignore it; the validator still reports it (TG706)
            if line.strip():
                yield lineno, line


def iter_records(path: Path | str) -> Iterator[Record]:
    """Stream every instruction of a corpus; raises :class:`InputError` at the first unreadable line."""
    for file in corpus_files(Path(path)):
        for lineno, line in iter_lines(file):
            yield Record(parse_line(line, file, lineno), file, lineno)


def iter_instructions(path: Path | str) -> Iterator[Instruction]:
    """Stream the instructions of a canonical corpus folder or ``.jsonl`` file (``tage_data.iter_load`` reads
    every format)."""
    for rec in iter_records(path):
        yield rec.instruction


def read_instructions(path: Path | str) -> list[Instruction]:
    """Every instruction of a canonical corpus folder or ``.jsonl`` file, in file order."""
    return list(iter_instructions(path))


def dump_instruction(instruction: Instruction) -> str:
    """One line of the canonical format (defaults left out, field order fixed)."""
    return instruction.model_dump_json(exclude_defaults=True)


def inventory_hashes() -> dict[str, str]:
    """sha256 of each inventory file, as a manifest or a model records what it was written against."""
    from .resources import schemas_dir

    root = schemas_dir() / "inventory"
    return {p.name: sha256_file(p) for p in sorted(root.glob("*.json"))}


@dataclass(frozen=True)
class Placed:
    """One instruction and the file of the corpus folder it goes to."""

    file: str
    split: str | None
    instruction: Instruction


def corpus_layout(instructions: Iterable[Instruction], *, split_files: bool = True,
                  file_of: Callable[[int, Instruction], tuple[str, str | None]] | None = None) -> Iterator[Placed]:
    """The in-memory core of :func:`write_corpus`: each instruction, in order, with its file and that file's
    split (``<split>.jsonl``, ``instructions.jsonl`` without a split or with ``split_files=False``)."""
    def by_split(_: int, ins: Instruction) -> tuple[str, str | None]:
        split = ins.split if split_files else None
        return f"{split_stem(split)}.jsonl", split

    place = file_of or by_split
    for i, ins in enumerate(instructions):
        file, split = place(i, ins)
        yield Placed(file, split, ins)


def _held(folder: Path) -> int:
    return sum(f.instructions for f in read_manifest(folder).files)


CORPUS_OUTPUT = OutputKind("tagE corpus folder", MANIFEST, _held)

ExtraFiles = Iterable[Path] | Callable[[], Mapping[str, str | bytes]]


def write_corpus(folder: Path | str, instructions: Iterable[Instruction], *, name: str, split_files: bool = True,
                 file_of: Callable[[int, Instruction], tuple[str, str | None]] | None = None,
                 extra_files: ExtraFiles = (), inputs: Iterable[Path | str] = (), allow_empty: bool = False,
                 **manifest_fields) -> Manifest:
    """Write a corpus folder atomically: one ``<split>.jsonl`` per split (``instructions.jsonl`` if none).

    ``file_of(index, instruction) -> (file name, split)`` chooses another layout (the annotator keeps the one it
    opened). ``extra_files`` go in beside the instruction files, inside the same swap: paths to copy (the
    annotator keeps an importer's repairs.jsonl), or a function called once every instruction is written that
    returns ``{file name: content}`` (an importer's report, which is complete only then; it may also raise to
    stop the write, as ``tage split`` does when its input changed meanwhile).

    The output guard checks ``folder`` first: it must not be or hold one of ``inputs`` (every file or folder the
    caller reads), and may only be missing, empty or an earlier corpus folder; an earlier corpus holding
    instructions is not replaced by an empty one unless ``allow_empty``.
    """
    folder = Path(folder)
    counts: dict[str, int] = {}
    split_of: dict[str, str | None] = {}
    vocabularies: set[str] = set()
    with guarded_output(folder, CORPUS_OUTPUT, inputs=inputs, allow_empty=allow_empty,
                        count=lambda: sum(counts.values())) as tmp:
        with SplitWriter(tmp) as out:
            for placed in corpus_layout(instructions, split_files=split_files, file_of=file_of):
                if placed.file not in counts and (problem := member_problem(tmp, placed.file)) is not None:
                    raise InputError(f"the file {placed.file!r} cannot be a file of the corpus folder: {problem}",
                                     file=str(folder), fix=f"use {RULE}")
                out.write(placed.file, dump_instruction(placed.instruction) + "\n")
                counts[placed.file] = counts.get(placed.file, 0) + 1
                split_of.setdefault(placed.file, placed.split)
                vocabularies.update(g.vocabulary for g in placed.instruction.grounding)
        _write_extra_files(tmp, extra_files, taken=set(counts) | {MANIFEST}, folder=folder)
        files = [CorpusFile(path=k, sha256=sha256_file(tmp / k), instructions=n, split=split_of[k])
                 for k, n in counts.items()]
        manifest = Manifest(name=name, files=files, vocabularies=sorted(vocabularies),
                            inventories=inventory_hashes(), **manifest_fields)
        (tmp / MANIFEST).write_text(manifest.model_dump_json(indent=2) + "\n", encoding="utf-8")
    return manifest


def _write_extra_files(tmp: Path, extra_files: ExtraFiles, taken: set[str], folder: Path) -> None:
    contents = extra_files() if callable(extra_files) else {Path(p).name: Path(p).read_bytes() for p in extra_files}
    for file, content in contents.items():
        if file in taken or name_problem(file) is not None:
            raise InputError(f"the file {file!r} cannot go beside the instruction files (it is one of them, "
                             "or not a plain file name)", file=str(folder),
                             fix="rename the extra file")
        if isinstance(content, bytes):
            (tmp / file).write_bytes(content)
        else:
            (tmp / file).write_text(content, encoding="utf-8")


def write_jsonl(path: Path | str, instructions: Iterable[Instruction]) -> int:
    """Write one JSON Lines file atomically; returns the number of instructions."""
    n = 0
    with atomic_write(path) as f:
        for ins in instructions:
            f.write(dump_instruction(ins))
            f.write("\n")
            n += 1
    return n


def load_manifest_or_none(path: Path | str) -> Manifest | None:
    path = Path(path)
    return read_manifest(path) if path.is_dir() and (path / MANIFEST).exists() else None


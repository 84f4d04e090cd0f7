"""Reading several annotators' copies of one queue: their names, and their instructions indexed by id."""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

from ..corpus import Record, iter_records
from ..errors import InputError, TageError
from ..model import Instruction, Status
from ..output_guard import real_path

ASSIGNMENT_FILE = "assignment.json"  # written by `tage assign` into every queue (and carried by the annotator)
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")

T = TypeVar("T")


def check_name(name: str, what: str = "annotator name") -> str:
    """Names become folder names (``tage assign``) and table headers: letters, digits, ``.``, ``_``, ``-``."""
    if not NAME.fullmatch(name):
        raise TageError(f"{what} {name!r} is not usable: letters, digits, '.', '_' and '-' only, starting with a "
                        "letter or digit", fix="e.g. --annotators ana,ben,chi")
    return name


def assigned_annotator(path: Path) -> str | None:
    """The annotator a queue written by ``tage assign`` belongs to (its assignment.json), else None."""
    file = Path(path) / ASSIGNMENT_FILE
    if not file.is_file():
        return None
    try:
        name = json.loads(file.read_text(encoding="utf-8")).get("annotator")
    except (OSError, ValueError, AttributeError):
        return None
    return name if isinstance(name, str) and NAME.fullmatch(name) else None


def corpus_names(paths: Sequence[Path], names: Sequence[str] = ()) -> list[str]:
    """One name per corpus: ``names`` when given, else the annotator its assignment.json names, else the
    folder's (or file's) name; repeats get ``-2``, ``-3``."""
    if names:
        if len(names) != len(paths):
            raise TageError(f"{len(names)} names for {len(paths)} corpora", fix="give one --names entry per corpus")
        if len(set(names)) != len(names):
            raise TageError(f"--names repeats a name: {','.join(names)}", fix="give every corpus its own name")
        return [check_name(n, "corpus name") for n in names]
    out: list[str] = []
    for p in paths:
        base = assigned_annotator(p) or (p.stem if p.is_file() else real_path(p).name) or "corpus"
        name, k = base, 2
        while name in out:
            name, k = f"{base}-{k}", k + 1
        out.append(name)
    return out


def index_corpus(path: Path, keep: Callable[[Record], T]) -> dict[str, T]:
    """``keep(record)`` for every instruction of the corpus, by id, in corpus order; a repeated id is an
    error (two versions of one instruction in one annotator's copy cannot be compared)."""
    out: dict[str, T] = {}
    where: dict[str, tuple[Path, int]] = {}
    for rec in iter_records(path):
        ident = rec.instruction.id
        if ident in where:
            f, line = where[ident]
            raise InputError(f"instruction id {ident!r} occurs twice (first at {f}:{line})", file=str(rec.file),
                             line=rec.line, fix="run `tage validate` (TG804) and remove or rename one of them")
        where[ident] = (rec.file, rec.line)
        out[ident] = keep(rec)
    return out


def is_annotated(ins: Instruction) -> bool:
    """An instruction someone has worked on: the annotator moves it out of ``todo`` at the first edit."""
    return ins.status is not Status.todo

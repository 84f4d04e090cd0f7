"""Source/target pairs for BART/T5 fine-tuning: the instruction and its tagE seq2seq string.

One file per split, JSON Lines (``{"id", "source", "target"}``) or TSV (``id<TAB>source<TAB>target`` under a
header). ``source`` is the tokens joined by spaces, ``target`` the release's seq2seq notation
(``placing : put , theme : book :book ; ...``) with groundings from one layer.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from ..codecs.seq2seq import Seq2SeqTask, parse_seq2seq, write_seq2seq
from ..errors import InputError, ParseError
from ..inventory import DEFAULT_VOCABULARY
from ..model import Instruction
from ..splitfiles import SplitWriter, by_split
from .common import ExportReport, export_folder, read_info, span_outside, split_files, write_info
from .release import instruction_to_seq2seq

FORMAT = "seq2seq"
FORMATS = ("jsonl", "tsv")
DROPS = ("modifiers; token positions (a phrase is written, not its span); letter case in the target; "
         "grounding layers other than the chosen one, and the extent of its chunks (one label per argument, "
         "'unk' where none); status, provenance, annotator, timestamps and notes. Instructions without tasks "
         "are skipped, and so are those with a span outside their tokens and those whose phrases hold ',', ';' "
         "or ':' (the notation cannot write them).")


@dataclass(frozen=True)
class Pair:
    id: str
    source: str
    target: tuple[Seq2SeqTask, ...]


def pair_of(ins: Instruction, vocabulary: str = DEFAULT_VOCABULARY) -> tuple[str, str]:
    """(source, target) of one annotated instruction; ValueError when the target cannot be written or would
    not read back (a phrase holding a separator, a type that is not a lowercase name)."""
    target = write_seq2seq(instruction_to_seq2seq(ins, vocabulary))
    try:
        parse_seq2seq(target)
    except ParseError as e:
        raise ValueError(f"the target would not read back: {e.message}") from None
    return " ".join(ins.tokens), target


def _line(ins: Instruction, vocabulary: str, fmt: str) -> str:
    """The instruction's line of a ``fmt`` file; ``ValueError`` says why it cannot be written."""
    if not ins.tasks:
        raise ValueError("no tasks (unannotated)")
    if (why := span_outside(ins)) is not None:
        raise ValueError(why)
    if fmt == "tsv" and any(c in ins.id for c in "\t\r\n"):
        raise ValueError("id holds a tab or newline")
    source, target = pair_of(ins, vocabulary)
    if fmt == "jsonl":
        return json.dumps({"id": ins.id, "source": source, "target": target}, ensure_ascii=False) + "\n"
    return f"{ins.id}\t{source}\t{target}\n"


def export_seq2seq(instructions: Iterable[Instruction], out: Path | str, *, vocabulary: str = DEFAULT_VOCABULARY,
                   fmt: str = "jsonl", inputs: Iterable[Path | str] = (), allow_empty: bool = False) -> ExportReport:
    """Write ``<split>.jsonl`` or ``<split>.tsv`` files; ``inputs`` and ``allow_empty`` go to the output guard."""
    if fmt not in FORMATS:
        raise InputError(f"unknown seq2seq file format {fmt!r}", fix=f"use one of {', '.join(FORMATS)}")
    report = ExportReport()
    header = "id\tsource\ttarget\n" if fmt == "tsv" else ""
    with export_folder(out, FORMAT, report, inputs=inputs, allow_empty=allow_empty) as tmp:
        with SplitWriter(tmp) as files:
            for key, line in by_split(instructions, lambda ins: _line(ins, vocabulary, fmt), report):
                files.write(f"{key}.{fmt}", line, header)
        write_info(tmp, FORMAT, report, DROPS, file_format=fmt, vocabulary=vocabulary)
    return report


def read_seq2seq_export(path: Path | str) -> Iterator[Pair]:
    """The pairs of an export folder (or one of its files), targets parsed back into tasks."""
    path = Path(path)
    if path.is_dir():
        files = split_files(path, f".{read_info(path, FORMAT).get('file_format', 'jsonl')}", FORMAT)
    else:
        files = [path]
    for file in files:
        yield from _read_file(file)


def _read_file(file: Path) -> Iterator[Pair]:
    tsv = file.suffix == ".tsv"
    try:
        fh = open(file, encoding="utf-8", newline="\n")
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror}", file=str(file)) from None
    with fh:
        for lineno, line in enumerate(fh, 1):
            line = line.rstrip("\n")
            if not line or (tsv and lineno == 1):
                continue
            if tsv:
                parts = line.split("\t")
                if len(parts) != 3:
                    raise InputError(f"expected 3 tab-separated columns, found {len(parts)}", file=str(file), line=lineno)
                ident, source, target = parts
            else:
                try:
                    rec = json.loads(line)
                    ident, source, target = rec["id"], rec["source"], rec["target"]
                except (json.JSONDecodeError, KeyError, TypeError):
                    raise InputError("not a JSON object with id, source and target", file=str(file), line=lineno) from None
            try:
                tasks = parse_seq2seq(target)
            except ParseError as e:
                raise InputError(f"target, character {e.position + 1}: {e.message}", file=str(file), line=lineno) from None
            yield Pair(ident, source, tasks)

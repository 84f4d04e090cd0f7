"""The tagE release CSVs -> the data model: one analysis shared by the validator and the importer.

:func:`analyse_row` reads a row tolerantly and returns the best instruction it can build, every finding,
and whether every error is unambiguously repairable. The validator reports the findings; the importer
(:class:`ReleaseConverter`) keeps the repaired instruction (status ``done``) or, when something needs a
person, the best-effort instruction with status ``needs_review`` and the findings in its notes, and logs
every repair in ``repairs.jsonl`` beside the instruction files. No row is dropped. The other direction is
:mod:`tage_data.exports.release`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from ..checks import canonicalize_types, check_instruction
from ..codecs.release_csv import CsvProblem, ReleaseRow, read_release_csv
from ..codecs.seq2seq import Seq2SeqTask, parse_seq2seq
from ..codecs.spanstring import scan_span_string
from ..errata import apply_erratum, load_errata
from ..errors import InputError, ParseError
from ..findings import Finding
from ..grounding import tags_from_chunks
from ..input_files import MiB, check_path, regular_file
from ..inventory import DEFAULT_VOCABULARY, Inventory, Vocabulary, load_inventory, load_vocabulary
from ..model import GroundingLayer, Instruction, Provenance, Status, Task
from .base import Converter, CorpusInfo, import_corpus

CORPUS = "tage-release"  # also the name of its recipe in corpora/recipes
SPLITS = ("train", "dev", "test")
REPAIR_LOG = "repairs.jsonl"
MAX_CSV_BYTES = 256 * MiB  # a CSV is read whole; the release's train.csv is 270 KB


@dataclass
class RowAnalysis:
    row: ReleaseRow
    instruction: Instruction
    findings: list[Finding] = field(default_factory=list)
    repairs: list[Finding] = field(default_factory=list)  # repairable findings that the instruction undoes

    @property
    def needs_review(self) -> bool:
        return self.instruction.status is Status.needs_review


def _compare_columns(tasks: tuple[Task, ...], tokens: list[str], s2s: tuple[Seq2SeqTask, ...]) -> list[Finding]:
    out: list[Finding] = []
    low = [t.lower() for t in tokens]

    def phrase(span) -> str:
        return " ".join(low[span.start : span.end + 1])

    if len(tasks) != len(s2s):
        out.append(Finding("", 0, "TG502", f"span column has {len(tasks)} tasks, seq2seq column {len(s2s)}"))
    for i, (t, s) in enumerate(zip(tasks, s2s)):
        where = f"task {i + 1}"
        if t.type.lower() != s.type:
            out.append(Finding("", 0, "TG503", f"{where}: {t.type} in the span column, {s.type} in seq2seq", text=s.type))
        if t.span.end < len(tokens) and phrase(t.span) != s.phrase:
            out.append(Finding("", 0, "TG504", f"{where}: phrase {phrase(t.span)!r} vs {s.phrase!r} in seq2seq", text=s.phrase))
        if len(t.arguments) != len(s.arguments):
            out.append(Finding("", 0, "TG505", f"{where}: {len(t.arguments)} arguments in the span column, "
                                               f"{len(s.arguments)} in seq2seq"))
        for j, (a, b) in enumerate(zip(t.arguments, s.arguments)):
            awhere = f"{where}, argument {j + 1}"
            if a.type.lower() != b.type:
                out.append(Finding("", 0, "TG506", f"{awhere}: {a.type} vs {b.type} in seq2seq", text=b.type))
            if a.span.end < len(tokens) and phrase(a.span) != b.phrase:
                out.append(Finding("", 0, "TG504", f"{awhere}: phrase {phrase(a.span)!r} vs {b.phrase!r} in seq2seq",
                                   text=b.phrase))
    return out


def _groundings(tasks: tuple[Task, ...], tokens: list[str], s2s: tuple[Seq2SeqTask, ...]) -> list[tuple[object, str]]:
    """(span, label) for every argument: by position where the columns agree, else by (type, phrase)."""
    low = [t.lower() for t in tokens]
    items = []
    for i, t in enumerate(tasks):
        s = s2s[i] if i < len(s2s) else None
        for j, a in enumerate(t.arguments):
            label = None
            phrase = " ".join(low[a.span.start : a.span.end + 1])
            if s is not None and j < len(s.arguments) and s.arguments[j].type == a.type.lower() and s.arguments[j].phrase == phrase:
                label = s.arguments[j].grounding
            else:
                for st in s2s:
                    for b in st.arguments:
                        if b.type == a.type.lower() and b.phrase == phrase:
                            label = b.grounding
                            break
                    if label:
                        break
            if label is not None:
                items.append((a.span, label))
    return items


def analyse_row(row: ReleaseRow, split: str | None, inv: Inventory | None = None, vocab: Vocabulary | None = None,
                corpus: str = CORPUS) -> RowAnalysis:
    inv = inv or load_inventory()
    vocab = vocab or load_vocabulary(DEFAULT_VOCABULARY)
    findings: list[Finding] = []
    tokens = row.input.split()
    if row.input != " ".join(tokens):
        findings.append(Finding("", 0, "TG602", "stray whitespace in the input text", text=repr(row.input[:60]),
                                fix="single spaces between words, none at the ends", repairable=True))
    scan = scan_span_string(row.tage_output, inv.argument_set)
    for issue in scan.issues:
        findings.append(Finding("", 0, issue.code, f"span column, character {issue.position + 1}: {issue.message}",
                                text=issue.excerpt, repairable=issue.repairable))
    raw_tasks = scan.tasks()
    raw = Instruction(id="_", text=" ".join(tokens), tokens=tuple(tokens), tasks=raw_tasks)
    findings += check_instruction(raw, inv, check_text=False)
    tasks = canonicalize_types(raw_tasks, inv)

    try:
        s2s = parse_seq2seq(row.seq2seq_output)
    except ParseError as e:
        findings.append(Finding("", 0, "TG501", f"seq2seq column, character {e.position + 1}: {e.message}",
                                text=row.seq2seq_output[max(0, e.position - 15) : e.position + 15]))
        s2s = ()
    else:
        findings += _compare_columns(tasks, tokens, s2s)
    in_range = all(a.span.end < len(tokens) for t in tasks for a in t.arguments)
    items = _groundings(tasks, tokens, s2s) if in_range else []
    for span, label in items:
        if label != vocab.unknown and label not in vocab:
            findings.append(Finding("", 0, "TG507", f"grounding {label!r} of {span} is not in {vocab.key}", text=label,
                                    fix=f"use a class of {vocab.key} or {vocab.unknown!r}"))
    items = [(s, l) for s, l in items if l == vocab.unknown or l in vocab]
    tags, conflicts = tags_from_chunks(len(tokens), items, vocab.unknown)
    for span, label, why in conflicts:
        findings.append(Finding("", 0, "TG508", f"argument {span} grounded as {label!r} {why}", text=label))

    errors = [f for f in findings if f.severity == "error"]
    status = Status.done if all(f.repairable for f in errors) else Status.needs_review
    split_part = f"{split}/" if split else ""
    ins = Instruction(
        id=f"{corpus}/{split_part}{row.index + 1:04d}",
        text=" ".join(tokens),
        tokens=tuple(tokens),
        tasks=tasks,
        grounding=(GroundingLayer(vocabulary=vocab.key, tags=tags),),
        split=split,
        status=status,
        provenance=Provenance(corpus=corpus, file=row.file.name, row=row.index + 1, extra={"line": row.line}),
        notes=tuple(f"{f.code}: {f.message}" for f in errors if not f.repairable),
    )
    for f in findings:
        f.file, f.line, f.id = str(row.file), row.line, ins.id
    return RowAnalysis(row, ins, findings, [f for f in findings if f.repairable])


def release_files(folder: Path) -> list[tuple[str, Path]]:
    """(split, csv path) of a release folder (``data/*.csv`` or ``*.csv``); each must be a regular file of at
    most :data:`MAX_CSV_BYTES` (it is read whole)."""
    fix = "pass the release folder that holds data/train.csv"
    folder = check_path(Path(folder), fix=fix)
    if not folder.is_dir():
        raise InputError("not a folder", file=str(folder), fix=fix)
    data = folder / "data" if (folder / "data").is_dir() else folder
    found = [(s, data / f"{s}.csv") for s in SPLITS if os.path.lexists(data / f"{s}.csv")]
    if not found:
        raise InputError("no train.csv, dev.csv or test.csv here", file=str(data),
                         fix="pass the release folder (with data/train.csv, data/dev.csv, data/test.csv)")
    for _, path in found:
        regular_file(path, "release CSV", max_bytes=MAX_CSV_BYTES)
    return found


def iter_release(folder: Path, problems: list[CsvProblem] | None = None, corpus: str = CORPUS) -> Iterator[RowAnalysis]:
    """Every row of a release folder, analysed; ids and provenance name ``corpus``."""
    inv, vocab = load_inventory(), load_vocabulary(DEFAULT_VOCABULARY)
    for split, path in release_files(folder):
        for row in read_release_csv(path, problems):
            yield analyse_row(row, split, inv, vocab, corpus)


@dataclass
class ImportReport:
    rows: int = 0
    by_split: dict[str, int] = field(default_factory=dict)
    repaired_rows: int = 0
    repairs: int = 0
    needs_review: list[str] = field(default_factory=list)
    corrected: int = 0  # rows changed by an erratum (--errata)
    log: list[dict] = field(default_factory=list)  # one entry per repair or unrepairable finding: repairs.jsonl


class ReleaseConverter(Converter[ImportReport]):
    """A release folder (``data/{train,dev,test}.csv`` or ``{train,dev,test}.csv``). ``name`` other than
    ``tage-release`` imports another corpus written in the release's format: its ids and provenance name it,
    and its manifest says what its own recipe says, or, without one, nothing of a license or citation."""

    def __init__(self, folder: Path | str, *, name: str = CORPUS, errata: Path | str | None = None):
        self.folder, self.name = Path(folder), name
        self.info = CorpusInfo.declared(name, description=f"{name}, imported from release-format CSV files by tage.")
        self.report = ImportReport()
        self.errata_file = None if errata is None else Path(errata)
        self.errata = None if errata is None else load_errata(errata)
        if self.errata is not None and self.errata.corpus != name:
            raise InputError(f"these errata are for {self.errata.corpus!r}, not {name!r}", file=str(errata),
                             fix="pass the errata of the corpus you import")

    def inputs(self) -> tuple[Path, ...]:
        return (self.folder,)

    def instructions(self) -> Iterator[Instruction]:
        report = self.report
        pending = self.errata.by_id() if self.errata is not None else {}
        for a in iter_release(self.folder, corpus=self.name):  # a file-level CSV error raises: nothing is written
            ins = a.instruction
            erratum = pending.pop(ins.id, None)
            if erratum is not None:
                ins = apply_erratum(ins, erratum, str(self.errata_file))
                report.corrected += 1
                report.log.append({"id": ins.id, "file": Path(a.row.file).name, "line": a.row.line,
                                   "code": erratum.finding, "action": "corrected", "message": erratum.why,
                                   "text": str(self.errata_file.name)})
            report.rows += 1
            report.by_split[ins.split] = report.by_split.get(ins.split, 0) + 1
            if a.repairs:
                report.repaired_rows += 1
                report.repairs += len(a.repairs)
            if a.needs_review:
                report.needs_review.append(ins.id)
            for f in a.findings:
                if f.repairable or f.severity == "error":
                    report.log.append({"id": ins.id, "file": Path(f.file).name, "line": f.line, "code": f.code,
                                       "action": "repaired" if f.repairable else "needs_review",
                                       "message": f.message, "text": f.text})
            yield ins
        if pending:  # raised before the corpus is swapped in: nothing is written
            raise InputError(f"{len(pending)} errata name no instruction of the release: "
                             f"{', '.join(sorted(pending)[:5])}", file=str(self.errata_file),
                             fix="the errata are for another version of the corpus")

    def report_files(self) -> dict[str, str]:
        return {REPAIR_LOG: "".join(json.dumps(entry, ensure_ascii=False) + "\n" for entry in self.report.log)}


def import_release(folder: Path | str, out: Path | str, *, name: str = CORPUS, allow_empty: bool = False,
                   errata: Path | str | None = None) -> ImportReport:
    """Convert a release folder into a canonical corpus at ``out`` (atomic), with ``repairs.jsonl`` beside
    the instruction files: one line per repair, unrepairable finding or erratum applied, naming the row.
    ``errata``: a file of reviewed corrections (tage_data/errata.py) to apply."""
    return import_corpus(ReleaseConverter(folder, name=name, errata=errata), out, allow_empty=allow_empty)

"""The strict validator: every problem of a corpus, each with a stable code, file and 1-based line.

Reads the canonical format (folders with a manifest, or ``.jsonl`` files) and the release CSV.
Instructions are checked one at a time as they stream past; only a hash per instruction is kept for the
checks across instructions (duplicates, conflicting annotations, test leakage). A folder's manifest is checked
against its files first (:mod:`tage_data.manifest_checks`), and only the members it may read are read.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from .atomic import recover_directory
from .checks import check_instruction, unusual_argument_findings
from .class_names import NameTable
from .codecs.release_csv import CsvProblem, read_release_csv
from .corpus import MANIFEST, iter_lines, parse_line
from .errors import InputError
from .findings import Finding
from .grounding_names import grounding_name_findings
from .inventory import (DEFAULT_VOCABULARY, Vocabulary, find_vocabulary, load_inventory, load_vocabulary,
                        load_vocabulary_file)
from .jsonfile import BOM, loads_unique
from .manifest_checks import Member, check_manifest, edited_finding
from .model import Instruction, Status
from .converters.release import analyse_row
from .names import RULE, name_problem
from .text import identity_key


@dataclass
class ValidationOptions:
    unusual_arguments: bool = False  # TG205 warnings (opt-in: the paper's table is not exhaustive)
    grounding_names: bool = False  # TG407-TG409 warnings (opt-in: corpora ground by their own conventions)
    select: frozenset[str] = frozenset()  # only these codes (prefixes allowed), if given
    ignore: frozenset[str] = frozenset()  # drop these codes (prefixes allowed)
    test_prefix: str = "test"  # splits whose names start with this are test splits (test, tests_seen, ...)
    cross_checks: bool = True  # TG801-TG804 need a small hash per instruction; off, memory is flat
    vocabularies: tuple[Path, ...] = ()  # vocabulary files outside schemas/vocabularies

    def keep(self, code: str) -> bool:
        if self.select and not any(code.startswith(s) for s in self.select):
            return False
        return not any(code.startswith(s) for s in self.ignore)


@dataclass
class ValidationSummary:
    files: int = 0
    instructions: int = 0
    errors: int = 0
    warnings: int = 0
    by_code: Counter = field(default_factory=Counter)

    def add(self, f: Finding) -> None:
        self.by_code[f.code] += 1
        if f.severity == "error":
            self.errors += 1
        else:
            self.warnings += 1


class _CrossChecks:
    """Duplicates within a split, identical inputs annotated differently, test inputs seen elsewhere.

    Only in-process hashes are kept (a few dozen bytes per instruction), so memory grows slowly.
    """

    def __init__(self, test_prefix: str):
        self.files: list[str] = []
        self.first: dict[int, tuple[int, int, str | None, int]] = {}  # text -> (file, line, split, annotation)
        self.splits: dict[int, frozenset] = {}  # only for texts seen in more than one split
        self.reported_leak: set[int] = set()
        self.ids: dict[int, tuple[int, int]] = {}
        self.is_test = lambda s: s is not None and s.startswith(test_prefix)

    def _file(self, file: str) -> int:
        if not self.files or self.files[-1] != file:
            self.files.append(file)
        return len(self.files) - 1

    def add(self, text: str, split: str | None, annotation: int, file: str, line: int, ident: str | None,
            annotated: bool = True) -> list[Finding]:
        """Unannotated instructions (status todo) take part in the id check only: a queue may hold the same
        sentence in several splits, and leakage matters once it is annotated."""
        out: list[Finding] = []
        fi = self._file(file)
        if ident is not None:
            h = hash(ident)
            seen_id = self.ids.get(h)
            if seen_id is not None:
                out.append(Finding(file, line, "TG804", f"id {ident!r} was already used at {self.files[seen_id[0]]}:{seen_id[1]}",
                                   text=ident, fix="ids must be unique in a corpus"))
            else:
                self.ids[h] = (fi, line)
        if not annotated:
            return out
        key = hash(identity_key(text))  # the splitter's text groups use the same key
        seen = self.first.get(key)
        if seen is None:
            self.first[key] = (fi, line, split, annotation)
            return out
        s_file, s_line, s_split, s_annotation = seen
        where = f"{self.files[s_file]}:{s_line}"
        if s_annotation != annotation:
            out.append(Finding(file, line, "TG802", f"same input as {where}, annotated differently", text=text[:60],
                               fix="make the annotations agree, or drop one"))
        elif split == s_split:
            out.append(Finding(file, line, "TG801", f"same input as {where} in split {split!r}", text=text[:60],
                               fix="drop the duplicate"))
        splits = self.splits.get(key, frozenset({s_split})) | {split}
        if len(splits) > 1:
            self.splits[key] = splits
        if key not in self.reported_leak and any(map(self.is_test, splits)) and not all(map(self.is_test, splits)):
            self.reported_leak.add(key)
            out.append(Finding(file, line, "TG803", f"input occurs in splits {sorted(map(str, splits))} (also {where})",
                               text=text[:60], fix="keep test inputs out of train and dev (tage split handles this)"))
        return out


def _annotation_key(ins: Instruction) -> int:
    return hash((ins.tasks, ins.grounding))


def _is_csv(path: Path) -> bool:
    return path.suffix.lower() == ".csv"


def expand_paths(paths: Iterable[Path | str]) -> list[Path]:
    """Files to validate: corpus folders, release folders (``data/*.csv``), ``.jsonl`` and ``.csv`` files."""
    out: list[Path] = []
    for p in map(Path, paths):
        recover_directory(p)  # a corpus whose swap was killed midway is put back first, as every reader does
        if not p.exists():
            raise InputError("no such file or folder", file=str(p))
        if p.is_dir() and not (p / MANIFEST).exists():
            csvs = sorted((p / "data").glob("*.csv")) if (p / "data").is_dir() else sorted(p.glob("*.csv"))
            jsonl = sorted(p.glob("*.jsonl"))
            if not csvs and not jsonl:
                raise InputError("folder holds no corpus (no manifest.json, .jsonl or .csv files)", file=str(p))
            out += csvs + jsonl
        elif p.is_dir():
            out.append(p)
        elif p.suffix.lower() in (".csv", ".jsonl", ".json"):
            out.append(p)
        else:
            raise InputError("unknown file type", file=str(p), fix="validate .jsonl, .csv files or corpus folders")
    return out


def _csv_split(file: Path) -> tuple[str | None, list[Finding]]:
    """A release CSV's split is its file name (train.csv): None, and a TG709, when that cannot be a split name."""
    problem = name_problem(file.stem)
    if problem is None:
        return file.stem, []
    return None, [Finding(str(file), 1, "TG709", f"the file name {file.name!r} cannot name a split ({problem}); its "
                          "rows are checked without a split", text=file.stem[:80], fix=f"rename the file: {RULE}")]


def validate_paths(paths: Iterable[Path | str], options: ValidationOptions | None = None,
                   summary: ValidationSummary | None = None) -> Iterator[Finding]:
    """Stream every finding for the given paths, in file order."""
    options = options or ValidationOptions()
    summary = summary if summary is not None else ValidationSummary()
    inv = load_inventory()
    vocab = load_vocabulary(DEFAULT_VOCABULARY)  # the release CSV's grounding column
    cross = _CrossChecks(options.test_prefix)

    def emit(found: Iterable[Finding]) -> Iterator[Finding]:
        for f in found:
            if options.keep(f.code):
                summary.add(f)
                yield f

    known: dict[str, Vocabulary | None] = {v.key: v for v in map(load_vocabulary_file, options.vocabularies)}

    def vocab_loader(key: str) -> Vocabulary | None:  # once per grounding layer of every instruction: memoised
        if key not in known:
            known[key] = find_vocabulary(key)
        return known[key]

    tables: dict[str, NameTable | None] = {}

    def table_of(key: str) -> NameTable | None:
        if key not in tables:
            vocabulary = vocab_loader(key)
            tables[key] = None if vocabulary is None else NameTable.of(vocabulary)
        return tables[key]

    def opt_in(ins: Instruction) -> list[Finding]:
        found = unusual_argument_findings(ins, inv) if options.unusual_arguments else []
        return found + (grounding_name_findings(ins, table_of) if options.grounding_names else [])

    for target in expand_paths(paths):
        members: list[Member | Path]
        if target.is_dir():
            check = check_manifest(target)
            yield from emit(check.findings)
            members = list(check.members)
        else:
            members = [target]
        for member in members:
            file = member.path if isinstance(member, Member) else member
            summary.files += 1
            if _is_csv(file):
                problems: list[CsvProblem] = []
                split, found = _csv_split(file)
                yield from emit(found)
                for row in read_release_csv(file, problems):
                    summary.instructions += 1
                    yield from emit(Finding(str(p.file), p.line, p.code, p.message, p.severity, p.text, p.fix) for p in problems)
                    problems.clear()
                    a = analyse_row(row, split, inv, vocab)
                    found = list(a.findings)
                    found += [_at(f, str(file), row.line, a.instruction.id) for f in opt_in(a.instruction)]
                    if options.cross_checks:
                        found += cross.add(row.input, split, _annotation_key(a.instruction), str(file), row.line, None)
                    yield from emit(found)
                yield from emit(Finding(str(p.file), p.line, p.code, p.message, p.severity, p.text, p.fix) for p in problems)
                continue
            if isinstance(member, Member):
                yield from emit(filter(None, [edited_finding(member)]))
            records = [0]
            yield from emit(_validate_jsonl(file, inv, options, cross, summary, vocab_loader, opt_in, records))
            if isinstance(member, Member):
                yield from emit(filter(None, [member.count_finding(records[0])]))


def _at(f: Finding, file: str, line: int, ident: str | None) -> Finding:
    f.file, f.line, f.id = file, line, ident
    return f


def _unreadable(file: Path, lineno: int, line: bytes, error: InputError) -> Finding:
    """The finding for a line the canonical reader refuses: not UTF-8 (TG703), a split that cannot be a file name
    (TG709), or anything else (TG704)."""
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError as e:
        return Finding(str(file), lineno, "TG703", f"not UTF-8: byte 0x{line[e.start]:02x} at offset {e.start} of the line",
                       text=repr(line[max(0, e.start - 20): e.start + 20]), fix="re-encode the file as UTF-8")
    try:
        data = loads_unique(text)
    except (ValueError, RecursionError):
        data = None
    split = data.get("split") if isinstance(data, dict) else None
    if isinstance(split, str) and name_problem(split) is not None:
        return Finding(str(file), lineno, "TG709", f"split name {split!r} cannot be a file name: {name_problem(split)}",
                       text=split[:80], fix=f"use {RULE}")
    return Finding(str(file), lineno, "TG704", error.message, text=text[:80], fix=error.fix)


def _starts_with_bom(file: Path) -> bool:
    try:
        with open(file, "rb") as fh:
            return fh.read(len(BOM)) == BOM
    except OSError:
        return False  # iter_lines says what is wrong


def _validate_jsonl(file: Path, inv, options: ValidationOptions, cross: _CrossChecks, summary: ValidationSummary,
                    vocab_loader, opt_in, records: list[int]) -> Iterator[Finding]:
    """Findings of one JSON Lines file; ``records[0]`` counts its (non-blank) lines, for the manifest's count."""
    if _starts_with_bom(file):  # looked at apart from the lines: a reader may strip it (RFC 8259 allows that)
        yield Finding(str(file), 1, "TG706", "file starts with a UTF-8 byte-order mark (ignored)",
                      fix="save the file as UTF-8 without BOM")
    for lineno, line in iter_lines(file):
        summary.instructions += 1
        records[0] += 1
        try:
            ins = parse_line(line, file, lineno)
        except InputError as e:
            yield _unreadable(file, lineno, line, e)
            continue
        found = check_instruction(ins, inv, vocab_loader) + opt_in(ins)
        for f in found:
            _at(f, str(file), lineno, ins.id)
        yield from found
        if options.cross_checks:
            yield from cross.add(ins.text, ins.split, _annotation_key(ins), str(file), lineno, ins.id,
                                 annotated=ins.status is not Status.todo)

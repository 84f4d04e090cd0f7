"""The tagE release CSV: columns ``input``, ``tage_output``, ``seq2seq_output``, one instruction a row.

:func:`read_release_csv` yields every row with its 1-based physical line and reports file-level
problems (encoding, header, field count) as :class:`CsvProblem` values instead of failing, so the
validator can list them all; :func:`write_release_csv` writes atomically.
"""

from __future__ import annotations

import codecs
import csv
import io
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from ..atomic import atomic_write
from ..errors import InputError
from ..findings import CODES

COLUMNS = ("input", "tage_output", "seq2seq_output")


@dataclass(frozen=True)
class ReleaseRow:
    file: Path
    line: int  # physical line where the record starts
    index: int  # 0-based data row
    input: str
    tage_output: str
    seq2seq_output: str


@dataclass(frozen=True)
class CsvProblem:
    file: Path
    line: int
    code: str
    message: str
    fix: str | None = None
    text: str = ""

    @property
    def severity(self) -> str:
        return CODES[self.code][0]


def _decode(path: Path, data: bytes, problems: list[CsvProblem]) -> str:
    if data.startswith(codecs.BOM_UTF8):
        problems.append(CsvProblem(path, 1, "TG706", "file starts with a UTF-8 byte-order mark (ignored)",
                                   "save the file as UTF-8 without BOM"))
        data = data[len(codecs.BOM_UTF8):]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        problems.append(CsvProblem(path, line, "TG703", f"not UTF-8: byte 0x{data[e.start]:02x} at offset {e.start}",
                                   "re-encode the file as UTF-8", repr(data[max(0, e.start - 20): e.start + 20])))
        return data.decode("utf-8", errors="replace")


@dataclass(frozen=True)
class _Record:
    line: int  # physical line where it starts
    fields: list[str] | None  # None: unreadable, for the reason in ``problem``
    problem: str = ""
    fix: str = ""


def _records(lines: list[str]) -> Iterator[_Record]:
    """Every CSV record of ``lines`` (physical lines, ends kept) with the line where it starts.

    A quote left open swallows the rows after it into one field. The ``csv`` module (in strict mode) mostly
    refuses such a record: the file ends inside the quote, or text follows the quote that closes it. Where it
    does not, the field holds line breaks followed by lines that look like rows (two commas or more). Either way
    the record is reported at the line where it starts, and reading goes on from the next physical line, so the
    rows the quote would swallow are read (and checked) as rows. A field over the module's size limit is
    reported the same way. A quoted field with a line break and no such lines is kept as it is.
    """
    pos = 0
    while pos < len(lines):
        reader = csv.reader((lines[i] for i in range(pos, len(lines))), strict=True)
        start = pos + 1
        try:
            for fields in reader:
                end = pos + reader.line_num
                swallowing = next((i for i, f in enumerate(fields) if _holds_rows(f)), None) if end > start else None
                if swallowing is not None:
                    yield _Record(start, None, f"the quote that opens field {swallowing + 1} on this line is not "
                                               f"closed on it: the field takes in the rows up to line {end}",
                                  "close the quote on this line (a quote inside a field is written twice: \"\")")
                    break
                yield _Record(start, fields)
                start = end + 1
            else:
                return
        except csv.Error as e:
            yield _record_error(start, pos + reader.line_num, str(e))
        pos = start  # go on with the line after the one where the unreadable record starts


def _holds_rows(field: str) -> bool:
    return any(line.count(",") >= 2 for line in field.splitlines()[1:])


def _record_error(start: int, stopped: int, error: str) -> _Record:
    if stopped > start or error == "unexpected end of data":
        where = "the file ends inside it" if error == "unexpected end of data" else f"the record runs on to line {stopped}"
        return _Record(start, None, f"a quote that opens on this line is not closed: {where} ({error})",
                       "close the quote on this line (a quote inside a field is written twice: \"\")")
    if "field limit" in error:
        return _Record(start, None, f"a field is longer than {csv.field_size_limit():,} characters, "
                                    "the CSV reader's limit",
                       "a field of a release CSV is one instruction or its annotation: is this a release CSV?")
    return _Record(start, None, f"quoting error: {error}",
                   'a quote inside a quoted field is written twice (""), and a closing quote ends the field')


def read_release_csv(path: Path | str, problems: list[CsvProblem] | None = None) -> Iterator[ReleaseRow]:
    """Rows of a release CSV. File-level problems go to ``problems``; with ``problems=None`` the first
    error-level problem raises :class:`InputError` instead."""
    path = Path(path)
    sink: list[CsvProblem] = [] if problems is None else problems

    def report(p: CsvProblem) -> None:
        if problems is None and p.severity == "error":
            raise InputError(p.message, file=str(p.file), line=p.line, fix=p.fix)
        sink.append(p)

    try:
        data = path.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read: {e.strerror}", file=str(path)) from None
    local: list[CsvProblem] = []
    text = _decode(path, data, local)
    for p in local:
        report(p)
    records = _records(list(io.StringIO(text, newline="")))
    header = next(records, None)
    if header is None:
        report(CsvProblem(path, 1, "TG701", "empty file: expected the header input,tage_output,seq2seq_output"))
        return
    if header.fields is None:
        report(CsvProblem(path, 1, "TG701", f"unreadable header: {header.problem}", header.fix))
        return
    names = [h.strip() for h in header.fields]
    if len(names) != len(COLUMNS) or set(names) != set(COLUMNS):
        report(CsvProblem(path, 1, "TG701", f"header is {','.join(header.fields)!r}",
                          fix="the first line must be: input,tage_output,seq2seq_output (each column once)",
                          text=",".join(header.fields)))
        return
    if names != header.fields:
        report(CsvProblem(path, 1, "TG708", "header names carry stray whitespace",
                          "write the header as input,tage_output,seq2seq_output"))
    index = 0
    for record in records:
        fields = record.fields
        if fields is None:
            report(CsvProblem(path, record.line, "TG702", record.problem, record.fix))
            index += 1
            continue
        if not fields or fields == [""]:
            continue
        if len(fields) != 3:
            report(CsvProblem(path, record.line, "TG702", f"expected 3 fields, found {len(fields)}",
                              fix="quote fields that contain commas", text=",".join(fields)[:80]))
            index += 1
            continue
        row = dict(zip(names, fields))
        yield ReleaseRow(path, record.line, index, row["input"], row["tage_output"], row["seq2seq_output"])
        index += 1


def write_release_csv(path: Path | str, rows: Iterable[tuple[str, str, str]]) -> int:
    n = 0
    with atomic_write(path, newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow(r)
            n += 1
    return n

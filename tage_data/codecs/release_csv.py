"""The tagE release CSV: columns ``input``, ``tage_output``, ``seq2seq_output``, one instruction a row.

:func:`read_release_csv` yields every row with its 1-based physical line and reports file-level
problems (encoding, header, field count) as :class:`CsvProblem` values instead of failing, so the
validator can list them all; :func:`write_release_csv` writes atomically.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from ..atomic import atomic_write
from ..errors import InputError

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
    severity: str = "error"
    fix: str | None = None
    text: str = ""


def _decode(path: Path, data: bytes, problems: list[CsvProblem]) -> str:
    if data.startswith(b"\xef\xbb\xbf"):
        problems.append(CsvProblem(path, 1, "TG703", "file starts with a UTF-8 byte-order mark", "warning",
                                   "save the file as UTF-8 without BOM"))
        data = data[3:]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        problems.append(CsvProblem(path, line, "TG703", f"not UTF-8: byte 0x{data[e.start]:02x} at offset {e.start}",
                                   "error", "re-encode the file as UTF-8", repr(data[max(0, e.start - 20): e.start + 20])))
        return data.decode("utf-8", errors="replace")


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
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = next(reader)
    except StopIteration:
        report(CsvProblem(path, 1, "TG701", "empty file: expected the header input,tage_output,seq2seq_output"))
        return
    except csv.Error as e:
        report(CsvProblem(path, 1, "TG701", f"unreadable header: {e}"))
        return
    if tuple(h.strip() for h in header) != COLUMNS:
        if set(h.strip() for h in header) == set(COLUMNS):
            order = [h.strip() for h in header]
        else:
            report(CsvProblem(path, 1, "TG701", f"header is {','.join(header)!r}",
                              fix="the first line must be: input,tage_output,seq2seq_output", text=",".join(header)))
            return
    else:
        order = list(COLUMNS)
        if tuple(header) != COLUMNS:
            report(CsvProblem(path, 1, "TG701", "header names carry stray whitespace", "warning",
                              "write the header as input,tage_output,seq2seq_output"))
    start, index = reader.line_num + 1, 0
    while True:
        try:
            fields = next(reader)
        except StopIteration:
            break
        except csv.Error as e:
            report(CsvProblem(path, start, "TG702", f"malformed CSV record: {e}", fix="check the quoting of this row"))
            break
        line, start = start, reader.line_num + 1
        if not fields or fields == [""]:
            continue
        if len(fields) != 3:
            report(CsvProblem(path, line, "TG702", f"expected 3 fields, found {len(fields)}",
                              fix="quote fields that contain commas", text=",".join(fields)[:80]))
            index += 1
            continue
        row = dict(zip(order, fields))
        yield ReleaseRow(path, line, index, row["input"], row["tage_output"], row["seq2seq_output"])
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

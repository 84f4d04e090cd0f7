"""What every export shares: one file per split, a folder written atomically, an ``export.json`` note.

The note is also the export's marker for the output guard (:mod:`tage_data.output_guard`): an export replaces
only a missing or empty folder or an earlier export of the same format, whole (no file of an earlier export
survives it), never the folder holding its input, and an export with instructions is not replaced by one
without unless ``allow_empty``.
"""

from __future__ import annotations

import contextlib
import json
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError
from ..jsonfile import load_json
from ..output_guard import OutputKind, check_output, guarded_output

INFO = "export.json"


def span_outside(ins) -> str | None:
    """Why an instruction's spans cannot be exported (a span past its last token), or None."""
    n = len(ins.tokens)
    for t in ins.tasks:
        for x in (t, *t.arguments, *(m for a in t.arguments for m in a.modifiers)):
            if x.span.end >= n:
                return f"span {x.span} ({x.type}) is outside the {n} tokens (tage validate reports it as TG112)"
    return None


@dataclass
class ExportReport:
    written: Counter = field(default_factory=Counter)  # instructions per split file
    skipped: list[tuple[str, str]] = field(default_factory=list)  # (instruction id, why)

    @property
    def total(self) -> int:
        return sum(self.written.values())


def export_kind(fmt: str) -> OutputKind:
    """An export of ``fmt``: a folder whose export.json names the format; it holds what its note counts."""
    def held(folder: Path) -> int:
        files = read_info(folder, fmt).get("files")
        if not isinstance(files, dict) or not all(isinstance(n, int) for n in files.values()):
            raise InputError(f"its {INFO} does not count the instructions of each file", file=str(folder / INFO))
        return sum(files.values())

    return OutputKind(f"`tage export {fmt}` output", INFO, held)


@contextlib.contextmanager
def export_folder(out: Path | str, fmt: str, report: ExportReport, *, inputs: Iterable[Path | str] = (),
                  allow_empty: bool = False) -> Iterator[Path]:
    """A temp folder that replaces ``out``, whole, only when the block succeeds and the output guard agrees
    (``out`` missing, empty, or an earlier export of ``fmt`` holding none of ``inputs``; not an earlier
    export with instructions replaced by one with none, unless ``allow_empty``)."""
    with guarded_output(out, export_kind(fmt), inputs=inputs, allow_empty=allow_empty,
                        count=lambda: report.total) as tmp:
        yield tmp


def check_replaceable(out: Path | str, fmt: str, inputs: Iterable[Path | str] = ()) -> None:
    """The output guard's checks, before any work is done (an export that builds its files in memory first)."""
    check_output(out, export_kind(fmt), inputs)


def write_info(folder: Path, fmt: str, report: ExportReport, drops: str, **extra) -> None:
    """The export's note; the last step inside :func:`export_folder`, so refusing here leaves ``out`` as it was."""
    if report.total == 0 and report.skipped:
        ident, why = report.skipped[0]
        raise InputError(f"nothing could be exported: all {len(report.skipped)} instructions were skipped "
                         f"({ident}: {why})",
                         fix="check --vocabulary against `tage stats` (its grounding labels name each layer)")
    info = {"format": fmt, "files": dict(report.written), "skipped": len(report.skipped), "drops": drops, **extra}
    (folder / INFO).write_text(json.dumps(info, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")


def read_info(folder: Path, fmt: str) -> dict:
    path = Path(folder) / INFO
    info = load_json(path, what=f"{INFO} (the note of every tage {fmt} export)",
                     fix=f"pass a folder written by `tage export {fmt}`")
    if not isinstance(info, dict) or info.get("format") != fmt:
        raise InputError(f"this is not a {fmt} export (format {info.get('format') if isinstance(info, dict) else '?'!r})",
                         file=str(path))
    return info


def split_files(folder: Path, suffix: str, fmt: str) -> list[Path]:
    """The split files of an export folder, in the order written (as listed in export.json)."""
    folder = Path(folder)
    if folder.is_file():
        return [folder]
    info = read_info(folder, fmt)
    return [folder / f"{name}{suffix}" for name in info.get("files", {})]

"""What every export shares: one file per split, a folder written atomically, an ``export.json`` note."""

from __future__ import annotations

import contextlib
import json
import re
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from ..atomic import atomic_directory
from ..errors import InputError
from ..jsonfile import load_json

INFO = "export.json"
UNSPLIT = "instructions"  # the file stem of instructions without a split, as in the canonical corpus


_SAFE_STEM = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")


def span_outside(ins) -> str | None:
    """Why an instruction's spans cannot be exported (a span past its last token), or None."""
    n = len(ins.tokens)
    for t in ins.tasks:
        for x in (t, *t.arguments, *(m for a in t.arguments for m in a.modifiers)):
            if x.span.end >= n:
                return f"span {x.span} ({x.type}) is outside the {n} tokens (tage validate reports it as TG112)"
    return None


def split_key(split: str | None) -> str:
    """The file stem for a split; a split name that is not a plain file name is refused."""
    key = split or UNSPLIT
    if not _SAFE_STEM.fullmatch(key):
        raise InputError(f"split name {key!r} cannot be a file name",
                         fix="use letters, digits, '_', '-' and '.' in split names")
    return key


@dataclass
class ExportReport:
    written: Counter = field(default_factory=Counter)  # instructions per split file
    skipped: list[tuple[str, str]] = field(default_factory=list)  # (instruction id, why)

    @property
    def total(self) -> int:
        return sum(self.written.values())


@contextlib.contextmanager
def export_folder(out: Path | str, fmt: str) -> Iterator[Path]:
    """A temp folder that replaces ``out`` only when the block succeeds. ``out`` may be missing, empty, or
    an earlier export (it holds ``export.json``); anything else is refused rather than overwritten."""
    check_replaceable(out, fmt)
    with atomic_directory(out) as tmp:
        yield tmp


def check_replaceable(out: Path | str, fmt: str) -> None:
    """Refuse an output that exists and is not an earlier export (before any work is done)."""
    out = Path(out)
    if out.exists() and (out.is_file() or (any(out.iterdir()) and not (out / INFO).exists())):
        raise InputError(f"refusing to replace something that is not a tage {fmt} export", file=str(out),
                         fix="choose a new output folder, or remove it first")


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

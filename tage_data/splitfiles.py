"""One file per split: the layout that the canonical corpus, the release CSVs and every export share.

A split's file is ``<split><suffix>`` (``instructions<suffix>`` for instructions without a split). The loop that
sorts instructions into those files is defined here once: :func:`by_split` converts each instruction and
names its file (skipping, and listing, what a format cannot hold), :func:`group_by_split` collects the results
per file for formats that build a whole file at once (a Dataset, a CSV), and :class:`SplitWriter` streams
lines into lazily opened files (line formats, where memory stays flat).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import IO, TypeVar

from .model import Instruction
from .names import check_file_name

UNSPLIT = "instructions"  # the file stem of instructions without a split

T = TypeVar("T")


def split_stem(split: str | None) -> str:
    """The file stem of a split. The data model already refuses a split name that is not a plain file name
    (names.py), but an instruction built with ``model_copy`` or ``model_construct`` is not validated: every
    writer checks again here, so no split name can put a file outside its folder (``../x``, ``a/b``, ``/x``)."""
    return check_file_name(split or UNSPLIT, "split name")


def by_split(instructions: Iterable[Instruction], convert: Callable[[Instruction], T], report,
             key: Callable[[str | None], str] = split_stem) -> Iterator[tuple[str, T]]:
    """``(file stem, convert(instruction))`` for each instruction, in the order they come.

    ``report`` (an :class:`~tage_data.exports.common.ExportReport`) counts what each file gets; an
    instruction that ``convert`` refuses with ``ValueError`` is skipped and listed there with the reason,
    never lost silently. ``key`` may raise :class:`~tage_data.errors.InputError` for a split name that cannot
    be a file name.
    """
    for ins in instructions:
        try:
            item = convert(ins)
        except ValueError as e:
            report.skipped.append((ins.id, str(e)))
            continue
        name = key(ins.split)
        report.written[name] += 1
        yield name, item


def group_by_split(instructions: Iterable[Instruction], convert: Callable[[Instruction], T], report,
                   key: Callable[[str | None], str] = split_stem) -> dict[str, list[T]]:
    """:func:`by_split`, collected: ``{file stem: [converted items]}``."""
    groups: dict[str, list[T]] = {}
    for name, item in by_split(instructions, convert, report, key):
        groups.setdefault(name, []).append(item)
    return groups


class SplitWriter:
    """Text files in ``folder``, each opened on its first line and all closed when the block ends."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.handles: dict[str, IO[str]] = {}

    def write(self, name: str, text: str, header: str = "") -> None:
        """Append ``text`` to the file ``name``; a new file starts with ``header`` (a TSV's column names)."""
        fh = self.handles.get(name)
        if fh is None:
            (self.folder / name).parent.mkdir(parents=True, exist_ok=True)
            fh = self.handles[name] = open(self.folder / name, "w", encoding="utf-8", newline="\n")
            fh.write(header)
        fh.write(text)

    def __enter__(self) -> "SplitWriter":
        return self

    def __exit__(self, *exc) -> None:
        for fh in self.handles.values():
            fh.close()

"""Reading instructions from any format the validator reads: a canonical corpus folder or ``.jsonl`` file, a
release CSV or a release folder (``data/*.csv``), found the way :func:`tage_data.validator.expand_paths` finds
them. Release rows are read as the importer reads them (:func:`tage_data.converters.release.analyse_row`), so
they carry spans and groundings. ``tage evaluate`` and :func:`tage_data.load` both read through here."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from .codecs.release_csv import read_release_csv
from .converters.release import SPLITS, analyse_row
from .corpus import Record, iter_records
from .errors import InputError
from .inventory import DEFAULT_VOCABULARY, load_inventory, load_vocabulary
from .validator import expand_paths


def _release_order(csv: Path) -> tuple[int, str]:
    """train, dev, test first (the release's and the importer's order), then any other file by name."""
    return (SPLITS.index(csv.stem) if csv.stem in SPLITS else len(SPLITS), csv.name)


def sources(path: Path | str) -> tuple[list[Path], list[Path]]:
    """(release CSV files, canonical corpora) at ``path``; one kind only."""
    targets = expand_paths([path])
    csvs = sorted((t for t in targets if t.is_file() and t.suffix.lower() == ".csv"), key=_release_order)
    canonical = [t for t in targets if t not in csvs]
    if csvs and canonical:
        raise InputError("folder holds both release CSVs and canonical .jsonl files", file=str(path),
                         fix="pass the release CSV or the canonical file itself")
    return csvs, canonical


def iter_instruction_records(path: Path | str) -> Iterator[Record]:
    """Every instruction at ``path`` in any format the validator reads, with its file and 1-based line.
    A release row's split is its file's name (``test.csv``: test). An unreadable file or record raises
    :class:`InputError` naming it."""
    csvs, canonical = sources(path)
    for corpus in canonical:
        yield from iter_records(corpus)
    if csvs:
        inv, vocab = load_inventory(), load_vocabulary(DEFAULT_VOCABULARY)
        for csv in csvs:
            for row in read_release_csv(csv):
                yield Record(analyse_row(row, csv.stem, inv, vocab).instruction, row.file, row.line)

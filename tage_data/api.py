"""The three calls most Python users start with, in the shape of ``datasets.load_dataset`` and spaCy's readers:

    import tage_data
    corpus = tage_data.load("corpora/household/corpus")          # {"train": [Instruction, ...], ...}
    test = tage_data.load("tage-release", split="test")          # a fetched public corpus, by recipe name
    for ins in tage_data.iter_load("big-queue/"): ...            # streaming, one instruction at a time
    findings = tage_data.validate("corpus/", "data/test.csv")    # [Finding, ...]
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path

from .corpus import Record
from .errors import InputError
from .findings import Finding
from .model import Instruction
from .recipes import default_destination, load_recipe, recipe_paths
from .reading import iter_instruction_records
from .validator import ValidationOptions, ValidationSummary, validate_paths


def _recipe_converter(name: str, folder: Path):
    """The converter that reads a fetched copy of the public corpus ``name``."""
    from .converters.huric import HuricConverter
    from .converters.release import ReleaseConverter

    readers = {"tage-release": ReleaseConverter, "huric": HuricConverter}
    if name not in readers:
        raise InputError(f"the recipe {name!r} has no reader", fix=f"convert it with `{load_recipe(name).importer}` "
                         "and load the corpus folder that writes")
    return readers[name](folder)


def _is_recipe(source: str) -> bool:
    return "/" not in source and any(p.stem == source for p in recipe_paths())


def iter_load_records(source: Path | str) -> Iterator[Record]:
    """Every instruction of ``source`` with its file and 1-based line: a canonical corpus folder or ``.jsonl``
    file, a release CSV or release folder (the formats ``tage validate`` reads), or the name of a public corpus
    with a recipe, read from where ``tage corpus fetch NAME`` put it."""
    if isinstance(source, str) and not Path(source).exists() and _is_recipe(source):
        folder = default_destination(source)
        if not folder.exists():
            raise InputError(f"the public corpus {source!r} has not been fetched", file=str(folder),
                             fix=f"run `tage corpus fetch {source}` (or --from a local copy) first")
        for ins in _recipe_converter(source, folder).instructions():
            yield Record(ins, folder, 0)  # where in HuRIC's files: ins.provenance
        return
    if not Path(source).exists():
        raise InputError("no such file or folder", file=str(source),
                         fix="give a corpus folder, a .jsonl file, a release CSV or folder, or a recipe name "
                         f"({', '.join(p.stem for p in recipe_paths())})")
    yield from iter_instruction_records(source)


def iter_load(source: Path | str, split: str | None = None) -> Iterator[Instruction]:
    """Stream the instructions of ``source`` (see :func:`iter_load_records`), only those of ``split`` if given.
    Memory stays flat however large the corpus."""
    for record in iter_load_records(source):
        if split is None or record.instruction.split == split:
            yield record.instruction


def load(source: Path | str, split: str | None = None) -> dict[str, list[Instruction]] | list[Instruction]:
    """All instructions of ``source``: ``{split: [Instruction, ...]}`` in file order, or with ``split`` just
    that split's list (an unknown split is an error naming the ones there are)."""
    by_split: dict[str, list[Instruction]] = {}
    for ins in iter_load(source):
        by_split.setdefault(ins.split or "", []).append(ins)
    if split is None:
        return by_split
    if split not in by_split:
        raise InputError(f"no instructions of split {split!r}", file=str(source),
                         fix=f"splits there: {', '.join(sorted(by_split)) or 'none'}")
    return by_split[split]


def validate(*paths: Path | str, select: Iterable[str] = (), ignore: Iterable[str] = (),
             unusual_arguments: bool = False, grounding_names: bool = False, cross_checks: bool = True,
             summary: ValidationSummary | None = None) -> list[Finding]:
    """Every finding of the strict validator on ``paths`` (corpus folders, ``.jsonl`` files, release CSVs or
    folders), in file order; the same checks and codes as ``tage validate``. ``select``/``ignore`` take codes
    or prefixes (``"TG1"``). Pass a :class:`ValidationSummary` to get the counts as well."""
    options = ValidationOptions(select=frozenset(select), ignore=frozenset(ignore),
                                unusual_arguments=unusual_arguments, grounding_names=grounding_names,
                                cross_checks=cross_checks)
    return list(validate_paths(paths, options, summary))

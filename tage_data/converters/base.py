"""One shape for every importer, after the builders of Hugging Face ``datasets``.

A converter is one class per source (the tagE release CSVs, HuRIC, ALFRED, spaCy DocBin, a saved
``DatasetDict``). It declares what the corpus is — :attr:`Converter.info`, read from the source's recipe in
``corpora/recipes`` where it has one, so a manifest never says something else than the recipe — yields the
source's instructions, and fills :attr:`Converter.report` (repairs, counts, problems) as it goes.

:func:`import_corpus` is the one function that writes a converter's corpus: the instruction files, the report
files the converter asks for (``repairs.jsonl``, ``huric-report.json``) and the manifest go into one atomic
swap, so a failure at any point, writing the report included, leaves the output folder as it was. The converter
names what it reads (:meth:`Converter.inputs`), so that the output guard refuses an output that is or holds it.

    report = import_corpus(ReleaseConverter(folder), out)
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Generic, TypeVar

from ..corpus import write_corpus
from ..model import Instruction
from ..recipes import load_recipe, recipe_paths

R = TypeVar("R")


@dataclass(frozen=True)
class CorpusInfo:
    """What the manifest says about a corpus (HF datasets' ``DatasetInfo``)."""

    name: str
    description: str = ""
    license: str | None = None
    citation: str | None = None
    homepage: str | None = None
    version: str = "1"

    @classmethod
    def from_recipe(cls, recipe: str, **overrides) -> "CorpusInfo":
        """The recipe's name, description, license, citation and homepage; ``overrides`` replace any of them."""
        r = load_recipe(recipe)
        fields = dict(name=r.name, description=r.description, license=r.license or None,
                      citation=r.citation or None, homepage=r.homepage or None)
        return cls(**{**fields, **overrides})

    @classmethod
    def declared(cls, name: str, **fields) -> "CorpusInfo":
        """The recipe's where ``corpora/recipes`` has one named ``name``, else what the converter declares."""
        if any(p.stem == name for p in recipe_paths()):
            return cls.from_recipe(name)
        return cls(name=name, **fields)

    def manifest_fields(self) -> dict:
        return {k: v for k, v in asdict(self).items() if k != "name"}


class Converter(ABC, Generic[R]):
    """A source of instructions. Subclasses set :attr:`info` and :attr:`report` in ``__init__`` and do their
    reading in :meth:`instructions`, so that nothing is read before the corpus writer asks for it."""

    info: CorpusInfo
    report: R

    @abstractmethod
    def inputs(self) -> tuple[Path, ...]:
        """The files and folders it reads: the output must not be or hold one of them."""

    @abstractmethod
    def instructions(self) -> Iterator[Instruction]:
        """Every instruction, in order, filling :attr:`report`. A problem that makes the source unusable raises
        :class:`~tage_data.errors.InputError` (nothing is written); a problem with one item is the report's."""

    def report_files(self) -> dict[str, str]:
        """Files to write beside the instruction files, ``{file name: text}``; called once :meth:`instructions`
        is exhausted, when the report is complete."""
        return {}


def import_corpus(converter: Converter[R], output: Path | str, *, allow_empty: bool = False) -> R:
    """Write the converter's corpus and report files at ``output`` in one atomic swap; returns its report. An
    earlier corpus with instructions is not replaced by an empty one unless ``allow_empty``."""
    info = converter.info
    write_corpus(output, converter.instructions(), name=info.name, extra_files=converter.report_files,
                 inputs=converter.inputs(), allow_empty=allow_empty, **info.manifest_fields())
    return converter.report


@dataclass
class SplitCounts:
    """The report of a converter that has nothing to report but what it read."""

    by_split: Counter = field(default_factory=Counter)

    @property
    def total(self) -> int:
        return sum(self.by_split.values())

    def counted(self, instructions: Iterable[Instruction]) -> Iterator[Instruction]:
        for ins in instructions:
            self.by_split[ins.split] += 1
            yield ins


class ReadBack(Converter[SplitCounts]):
    """A lossless tagE export read back into a corpus: :meth:`read` is the export module's reader."""

    default_name: str

    def __init__(self, path: Path | str, *, name: str | None = None):
        self.path = Path(path)
        self.info = CorpusInfo(name=name or self.default_name)
        self.report = SplitCounts()

    @staticmethod
    @abstractmethod
    def read(path: Path) -> Iterator[Instruction]:
        """The export's instructions."""

    def inputs(self) -> tuple[Path, ...]:
        return (self.path,)

    def instructions(self) -> Iterator[Instruction]:
        return self.report.counted(self.read(self.path))

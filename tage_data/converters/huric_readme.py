"""Reading the counts in HuRIC's own README (Table 1, and the frame tables 2 and 3) to check a conversion.

The README is Markdown with HTML inside: Table 1 has a row per statistic with one column per language;
Tables 2 and 3 lay three frames side by side, each a bold frame row (``**Motion** | 143``) followed by its
frame elements (``<span ...>Goal</span> | 129``). A row's cells are read in pairs, the pair's position
telling which of the three frames an element belongs to. A line that is not a table row ends nothing; the
caption ``Table N:`` ends a table.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError
from ..input_files import MiB, read_bytes
from ..model import Instruction

MAX_README_BYTES = 4 * MiB  # HuRIC's README is 20 KB
_TAG = re.compile(r"<[^>]+>")
_LANGUAGE_TABLES = {"2": "en", "3": "it"}
_TABLE1_ROWS = {"number of examples": "examples", "number of frames": "frame_types",
                "number of predicates": "predicates", "number of roles": "roles"}


@dataclass
class ReadmeTables:
    languages: tuple[str, ...] = ("en", "it")
    examples: dict[str, int] = field(default_factory=dict)
    frame_types: dict[str, int] = field(default_factory=dict)
    predicates: dict[str, int] = field(default_factory=dict)
    roles: dict[str, int] = field(default_factory=dict)  # distinct frame element names
    frames: dict[tuple[str, str], int] = field(default_factory=dict)  # (language, frame) -> examples
    elements: dict[tuple[str, str, str], int] = field(default_factory=dict)  # (language, frame, element) -> n


def _clean(cell: str) -> tuple[str, bool]:
    """Cell text without markup, and whether it was bold (a frame name)."""
    bold = "**" in cell
    text = _TAG.sub("", cell).replace("**", "").replace("*", "").replace("\\_", "_").strip()
    return text, bool(bold)


def _cells(line: str) -> list[str]:
    line = line.strip()
    if line.startswith("|"):
        line = line[1:]
    if line.endswith("|"):
        line = line[:-1]
    return [c for c in line.split("|")]


def parse_readme_tables(text: str) -> ReadmeTables:
    tables = ReadmeTables()
    lines = text.splitlines()
    # Table 1: "| *Number of examples* | 656 | 241 |"
    for line in lines:
        cells = [_clean(c)[0] for c in _cells(line)]
        if len(cells) >= 3 and cells[0].lower() in _TABLE1_ROWS:
            target = getattr(tables, _TABLE1_ROWS[cells[0].lower()])
            for lang, value in zip(tables.languages, cells[1:3]):
                if value.replace(",", "").isdigit():
                    target[lang] = int(value.replace(",", ""))
    # Tables 2 and 3: rows until their caption "Table 2: ..." / "Table 3: ..."
    block: list[str] = []
    for line in lines:
        m = re.match(r"\s*Table (\d+):", line)
        if m:
            lang = _LANGUAGE_TABLES.get(m.group(1))
            if lang:
                _read_frame_table(block, lang, tables)
            block = []
            continue
        block.append(line)
    return tables


def _read_frame_table(lines: list[str], lang: str, tables: ReadmeTables) -> None:
    current: dict[int, str] = {}
    for line in lines:
        if "|" not in line or set(line.strip()) <= set("|-: "):
            continue
        cells = [_clean(c) for c in _cells(line)]
        for col in range(0, len(cells) - 1, 2):
            (name, bold), (value, _) = cells[col], cells[col + 1]
            value = value.replace(",", "")
            if not name or not value.isdigit():
                continue
            if bold:
                current[col // 2] = name
                tables.frames[(lang, name)] = int(value)
            elif col // 2 in current:
                key = (lang, current[col // 2], name)
                tables.elements[key] = tables.elements.get(key, 0) + int(value)


def read_readme_tables(path: Path) -> ReadmeTables:
    try:
        return parse_readme_tables(read_bytes(path, "HuRIC README", max_bytes=MAX_README_BYTES).decode("utf-8"))
    except UnicodeDecodeError as e:
        raise InputError(f"the HuRIC README is not UTF-8 (byte {e.start})", file=str(path)) from None


# ----------------------------------------------------------------------------------------------- README check

@dataclass
class Disagreement:
    what: str  # "examples", "frame types", "predicates", "roles", "frame", "frame element"
    language: str
    name: str
    data: int
    readme: int
    data_sentences: int | None = None  # for frames: sentences holding the frame, when it differs from instances

    @property
    def difference(self) -> int:
        return self.data - self.readme

    def __str__(self) -> str:
        extra = f" ({self.data_sentences} sentences)" if self.data_sentences is not None else ""
        name = f" {self.name}" if self.name else ""
        return (f"{self.language} {self.what}{name}: data {self.data}{extra}, README {self.readme} "
                f"({self.difference:+d})")


@dataclass
class ReadmeComparison:
    readme_found: bool
    checked: int = 0
    agree: int = 0
    disagreements: list[Disagreement] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {"readme_found": self.readme_found, "checked": self.checked, "agree": self.agree,
                "disagreements": [{**d.__dict__, "difference": d.difference} for d in self.disagreements]}


@dataclass
class ConvertedCounts:
    """Counts over the converted instructions, from each one's HuRIC provenance (what the README counts)."""

    examples: Counter = field(default_factory=Counter)  # language -> examples
    frames: Counter = field(default_factory=Counter)  # (language, frame) -> instances
    frame_sentences: Counter = field(default_factory=Counter)  # (language, frame) -> examples holding it
    elements: Counter = field(default_factory=Counter)  # (language, frame, element) -> n

    def add(self, ins: Instruction) -> None:
        extra = ins.provenance.extra if ins.provenance else {}
        lang = extra.get("language")
        if lang is None:
            return
        self.examples[lang] += 1
        names = set()
        for fr in extra.get("frames", ()):
            self.frames[(lang, fr["frame"])] += 1
            names.add(fr["frame"])
            for el in fr["elements"]:
                self.elements[(lang, fr["frame"], el["element"])] += 1
        for name in names:
            self.frame_sentences[(lang, name)] += 1


def compare_with_readme(counts: ConvertedCounts, tables: ReadmeTables | None,
                        languages: Iterable[str] = ()) -> ReadmeComparison:
    """The README's tables against the converted counts; ``languages`` (empty: all): those converted, the only ones
    whose tables are compared."""
    if tables is None:
        return ReadmeComparison(readme_found=False)
    cmp = ReadmeComparison(readme_found=True)
    asked = frozenset(languages)

    def check(what: str, lang: str, name: str, data: int, readme: int, sentences: int | None = None) -> None:
        if asked and lang not in asked:
            return
        cmp.checked += 1
        if data == readme:
            cmp.agree += 1
        else:
            cmp.disagreements.append(Disagreement(what, lang, name, data, readme,
                                                  sentences if sentences not in (None, data) else None))

    for lang, n in tables.examples.items():
        check("examples", lang, "", counts.examples[lang], n)
    for lang, n in tables.frame_types.items():
        check("frame types", lang, "", len({f for (lg, f) in counts.frames if lg == lang}), n)
    for lang, n in tables.predicates.items():
        check("predicates", lang, "", sum(v for (lg, _), v in counts.frames.items() if lg == lang), n)
    for lang, n in tables.roles.items():
        check("roles", lang, "", len({el for (lg, _, el) in counts.elements if lg == lang}), n)
    for (lang, frame), n in sorted(tables.frames.items()):
        check("frame", lang, frame, counts.frames[(lang, frame)], n, counts.frame_sentences[(lang, frame)])
    for (lang, frame), n in sorted(counts.frames.items()):  # frames in the data the README does not list
        if lang in tables.languages and (lang, frame) not in tables.frames:
            check("frame", lang, frame, n, 0)
    for key, n in sorted(tables.elements.items()):
        check("frame element", key[0], f"{key[1]}.{key[2]}", counts.elements[key], n)
    for key, n in sorted(counts.elements.items()):
        if key[0] in tables.languages and key not in tables.elements:
            check("frame element", key[0], f"{key[1]}.{key[2]}", n, 0)
    return cmp

"""Reading the counts in HuRIC's own README (Table 1, and the frame tables 2 and 3) to check a conversion.

The README is Markdown with HTML inside: Table 1 has a row per statistic with one column per language;
Tables 2 and 3 lay three frames side by side, each a bold frame row (``**Motion** | 143``) followed by its
frame elements (``<span ...>Goal</span> | 129``). A row's cells are read in pairs, the pair's position
telling which of the three frames an element belongs to. A line that is not a table row ends nothing; the
caption ``Table N:`` ends a table.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError
from ..input_files import MiB, read_bytes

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

"""The annotation guidelines (a Markdown file), split by heading so a picker can show the section for the
highlighted type."""

from __future__ import annotations

import os
import re
from functools import cache
from pathlib import Path

DEFAULT = Path(__file__).resolve().parent / "annotation-guidelines.md"  # package data, so a wheel has it


def guidelines_path() -> Path:
    env = os.environ.get("TAGE_GUIDELINES")
    return Path(env) if env else DEFAULT


@cache
def load(path: Path | None = None) -> tuple[str, dict[str, str]]:
    """(the whole text, {heading word: section text}); a missing file gives a note instead."""
    path = path or guidelines_path()
    try:
        text = path.read_text(encoding="utf-8")
    except OSError:
        note = f"*No guidelines file at {path}* (set TAGE_GUIDELINES to one)."
        return note, {}
    sections: dict[str, str] = {}
    heading, lines = None, []
    for line in text.splitlines():
        m = re.match(r"^#{2,4}\s+`?([A-Za-z_][\w-]*)`?", line)
        if m:
            if heading:
                sections.setdefault(heading, "\n".join(lines).strip())
            heading, lines = m.group(1), [line]
        elif heading:
            lines.append(line)
    if heading:
        sections.setdefault(heading, "\n".join(lines).strip())
    return text, sections


def section(name: str) -> str | None:
    _, sections = load()
    return sections.get(name) or sections.get(name.lower()) or next(
        (v for k, v in sections.items() if k.lower() == name.lower()), None)

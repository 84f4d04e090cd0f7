"""Validator findings and the registry of their stable codes (like a linter's).

Codes are grouped: TG1xx span-string syntax, TG2xx types, TG3xx structure, TG4xx grounding layers,
TG5xx span column vs seq2seq column, TG6xx text and tokens, TG7xx files, TG8xx across instructions, TG9xx a
model's suggestion layer (:mod:`tage_data.suggestions`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

# code -> (severity, short name): one severity per code, so that a finding, --list-codes, the summary table and
# --select/--ignore always agree. The table in README.md lists the same (tests/test_docs.py checks it).
CODES: dict[str, tuple[str, str]] = {
    "TG101": ("warning", "space after a modifier's dash"),
    "TG102": ("warning", "stray whitespace in the span string"),
    "TG103": ("error", "doubled dash before a modifier"),
    "TG104": ("error", "empty element (stray separator)"),
    "TG105": ("error", "malformed element"),
    "TG106": ("error", "unexpected character"),
    "TG107": ("error", "missing ';' between elements"),
    "TG111": ("error", "reversed span"),
    "TG112": ("error", "span outside the tokens"),
    "TG201": ("error", "unknown type"),
    "TG202": ("error", "mis-cased type"),
    "TG203": ("error", "type in the wrong position"),
    "TG204": ("error", "near-duplicate modifier name"),
    "TG205": ("warning", "argument type unusual for the task type"),
    "TG301": ("warning", "task with no arguments"),
    "TG302": ("error", "the same substructure twice"),
    "TG303": ("error", "the same argument twice in one task"),
    "TG304": ("warning", "the same task span and type in two substructures"),
    "TG305": ("warning", "overlapping arguments"),
    "TG306": ("warning", "argument overlaps its own task's span"),
    "TG307": ("warning", "argument overlaps another task's span"),
    "TG401": ("error", "malformed BIO tag"),
    "TG402": ("error", "grounding label outside the vocabulary"),
    "TG403": ("error", "I- tag not after B-/I- of the same class"),
    "TG404": ("error", "grounding layer length differs from the tokens"),
    "TG405": ("error", "unknown detector vocabulary"),
    "TG406": ("error", "two grounding layers for one vocabulary"),
    "TG407": ("warning", "grounded words name another class"),
    "TG408": ("warning", "grounded word spelt almost like its class's name"),
    "TG409": ("warning", "the class's name is beside its chunk"),
    "TG501": ("error", "seq2seq column unreadable"),
    "TG502": ("error", "columns disagree on the number of tasks"),
    "TG503": ("error", "columns disagree on a task type"),
    "TG504": ("error", "columns disagree on a phrase"),
    "TG505": ("error", "columns disagree on the number of arguments"),
    "TG506": ("error", "columns disagree on an argument type"),
    "TG507": ("error", "seq2seq grounding label outside the vocabulary"),
    "TG508": ("error", "overlapping arguments grounded to different classes"),
    "TG601": ("error", "tokens do not match the text"),
    "TG602": ("warning", "stray whitespace in the input text"),
    "TG603": ("error", "instruction has no tasks"),
    "TG604": ("error", "control character in the text"),
    "TG701": ("error", "CSV header problem"),
    "TG702": ("error", "CSV record problem"),
    "TG703": ("error", "encoding problem (not UTF-8)"),
    "TG704": ("error", "unreadable canonical record"),
    "TG705": ("error", "manifest does not match the files"),
    "TG706": ("warning", "byte-order mark at the start of a file"),
    "TG707": ("warning", "file edited since the manifest was written"),
    "TG708": ("warning", "stray whitespace in the CSV header"),
    "TG709": ("error", "name that cannot be a file name"),
    "TG801": ("warning", "duplicate input within a split"),
    "TG802": ("error", "identical inputs annotated differently"),
    "TG803": ("error", "test input also occurs in train or dev"),
    "TG804": ("error", "duplicate instruction id"),
    "TG901": ("error", "suggestion span outside the tokens"),
    "TG902": ("error", "unknown type in a suggestion"),
    "TG903": ("error", "suggested grounding label outside the vocabulary"),
    "TG904": ("error", "suggested chunks without a known vocabulary"),
    "TG905": ("error", "overlapping suggested chunks"),
    "TG906": ("warning", "the same suggestion twice"),
    "TG907": ("warning", "open suggestions on an instruction marked done"),
}


@dataclass
class Finding:
    file: str
    line: int
    code: str
    message: str
    severity: str = ""
    text: str = ""
    fix: str | None = None
    id: str | None = None
    repairable: bool = False

    def __post_init__(self) -> None:
        severity = CODES[self.code][0]
        if self.severity and self.severity != severity:  # a bug in a check, not in the input
            raise ValueError(f"{self.code} is of severity {severity}; a {self.severity} needs a code of its own")
        self.severity = severity

    def as_dict(self) -> dict:
        d = asdict(self)
        return {k: v for k, v in d.items() if v not in (None, "")}

    def sort_key(self) -> tuple:
        return (self.file, self.line, self.code)

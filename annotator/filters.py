"""The queue filter: words, ``status:``, ``type:``, ``problem:`` and ``confidence:`` terms and a ``sort:``
order, checked when typed.

``confidence:<0.6`` (also ``<=``, ``>``, ``>=``) keeps the instructions whose suggestion layer's score (the
model's confidence in the instruction, tage_data.suggestions) passes the comparison; instructions without
suggestions never pass it. ``sort:confidence`` orders the queue by that score, lowest (most uncertain) first,
instructions without suggestions last.

Words and ``type:`` are first looked for in the corpus's bytes with one regex pass (C speed), so that only
the lines that can match are parsed; ``problem:`` needs the validator and so parses every instruction.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from tage_data.errors import InputError
from tage_data.findings import CODES, Finding
from tage_data.inventory import Inventory, load_inventory
from tage_data.model import Status

_PROBLEM_WORDS = {"any", "error", "errors", "warning", "warnings"}
_TERM = re.compile(r"^([A-Za-z_]+):(.*)$")
_COMPARISON = re.compile(r"^(<=|>=|<|>)\s*([0-9]*\.?[0-9]+)$")
_COMPARE = {"<": float.__lt__, "<=": float.__le__, ">": float.__gt__, ">=": float.__ge__}
SORTS = ("confidence",)


@dataclass(frozen=True)
class Filter:
    text: str = ""
    status: frozenset[Status] = frozenset()
    task_type: str | None = None
    problem: str | None = None  # a code prefix (TG3), "error", "warning" or "any"
    confidence: tuple[str, float] | None = None  # ("<", 0.6): the suggestion layer's score compared
    sort: str | None = None  # "confidence": lowest suggestion score first

    @classmethod
    def parse(cls, query: str, inventory: Inventory | None = None) -> "Filter":
        """Parse the search box; an unknown term or value is an error that says what is allowed."""
        words, statuses, task_type, problem, confidence, sort = [], set(), None, None, None, None
        for part in query.split():
            m = _TERM.match(part)
            if not m:
                words.append(part.lower())
                continue
            key, value = m.group(1).lower(), m.group(2)
            if key == "status":
                for v in filter(None, value.split(",")):
                    try:
                        statuses.add(Status(v.lower().replace("-", "_")))
                    except ValueError:
                        raise InputError(f"unknown status {v!r}",
                                         fix="use status:todo, in_progress, done or needs_review (comma-separated)") from None
            elif key == "type":
                inv = inventory or load_inventory()
                canonical = inv.canonical_type(value, "task")
                if canonical is None:
                    raise InputError(f"unknown task type {value!r}",
                                     fix=f"use one of {', '.join(inv.task_types)}")
                task_type = canonical
            elif key == "problem":
                problem = value or "any"
                p = problem.lower()
                if p not in _PROBLEM_WORDS and not any(code.lower().startswith(p) for code in CODES):
                    raise InputError(f"unknown problem {value!r}",
                                     fix="use problem:any, error, warning or a finding code or prefix (TG3, TG303)")
            elif key == "confidence":
                c = _COMPARISON.match(value.strip())
                if c is None or not 0.0 <= float(c.group(2)) <= 1.0:
                    raise InputError(f"confidence:{value} is not a comparison with a score",
                                     fix="write confidence:<0.6 (or <=, >, >=; a score from 0 to 1)")
                confidence = (c.group(1), float(c.group(2)))
            elif key == "sort":
                if value.lower() not in SORTS:
                    raise InputError(f"unknown sort order {value!r}",
                                     fix="use sort:confidence (lowest suggestion score first)")
                sort = value.lower()
            else:
                raise InputError(f"unknown filter term {key}:",
                                 fix="terms are status:, type:, problem:, confidence: and sort:; other words match the text or id")
        return cls(" ".join(words), frozenset(statuses), task_type, problem, confidence, sort)

    @property
    def empty(self) -> bool:
        return not (self.text or self.status or self.task_type or self.problem or self.confidence or self.sort)

    def needs_instruction(self) -> bool:
        return bool(self.text or self.task_type or self.problem or self.confidence or self.sort)

    def confidence_matches(self, score: float | None) -> bool:
        """Does an instruction whose suggestion layer has ``score`` (None: no layer) pass ``confidence:``?"""
        if self.confidence is None:
            return True
        op, bound = self.confidence
        return score is not None and _COMPARE[op](float(score), bound)

    def describe(self) -> str:
        parts = [self.text] if self.text else []
        parts += [f"status:{','.join(sorted(s.value for s in self.status))}"] if self.status else []
        parts += [f"type:{self.task_type}"] if self.task_type else []
        parts += [f"problem:{self.problem}"] if self.problem else []
        parts += [f"confidence:{self.confidence[0]}{self.confidence[1]:g}"] if self.confidence else []
        parts += [f"sort:{self.sort}"] if self.sort else []
        return " ".join(parts)

    def byte_patterns(self) -> list[re.Pattern]:
        """Regexes every matching line's bytes must match (a prefilter; empty when none is safe)."""
        out = []
        # a phrase of plain ASCII without quotes or backslashes is written as itself inside the JSON string
        if self.text and self.text.isascii() and not set(self.text) & set('"\\'):
            out.append(re.compile(re.escape(self.text.encode()), re.IGNORECASE))
        if self.task_type:
            out.append(re.compile(rb'"type"\s*:\s*"' + re.escape(self.task_type.encode()) + rb'"', re.IGNORECASE))
        if self.confidence:  # only an instruction with a suggestion layer can pass
            out.append(re.compile(rb'"suggestions"\s*:\s*\{'))
        return out


def problem_matches(findings: list[Finding], problem: str) -> bool:
    p = problem.lower()
    if p == "any":
        return bool(findings)
    if p in ("error", "errors"):
        return any(f.severity == "error" for f in findings)
    if p in ("warning", "warnings"):
        return any(f.severity == "warning" for f in findings)
    return any(f.code.lower().startswith(p) for f in findings)

"""Corpus statistics per split, and their comparison with a corpus's published reference tables."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field

from .grounding import chunks
from .model import Instruction

ALL = "all"


@dataclass
class SplitStats:
    instructions: int = 0
    single_task: int = 0
    multi_task: int = 0
    tasks: int = 0
    arguments: int = 0
    modifiers: int = 0
    tokens: int = 0
    max_tokens: int = 0
    max_tasks: int = 0
    max_arguments: int = 0
    task_types: Counter = field(default_factory=Counter)
    argument_types: Counter = field(default_factory=Counter)
    modifier_types: Counter = field(default_factory=Counter)
    grounding_labels: Counter = field(default_factory=Counter)  # "vocabulary:class" -> chunks
    tasks_per_instruction: Counter = field(default_factory=Counter)
    status: Counter = field(default_factory=Counter)

    def add(self, ins: Instruction) -> None:
        n_tasks = len(ins.tasks)
        self.instructions += 1
        self.single_task += n_tasks == 1
        self.multi_task += n_tasks > 1
        self.tasks += n_tasks
        self.tokens += len(ins.tokens)
        self.max_tokens = max(self.max_tokens, len(ins.tokens))
        self.max_tasks = max(self.max_tasks, n_tasks)
        self.tasks_per_instruction[n_tasks] += 1
        self.status[ins.status.value] += 1
        for t in ins.tasks:
            self.task_types[t.type] += 1
            self.arguments += len(t.arguments)
            self.max_arguments = max(self.max_arguments, len(t.arguments))
            for a in t.arguments:
                self.argument_types[a.type] += 1
                self.modifiers += len(a.modifiers)
                for m in a.modifiers:
                    self.modifier_types[m.type] += 1
        for layer in ins.grounding:
            for c in chunks(layer.tags):
                self.grounding_labels[f"{layer.vocabulary}:{c.label}"] += 1

    @property
    def mean_tokens(self) -> float:
        return self.tokens / self.instructions if self.instructions else 0.0

    @property
    def mean_tasks(self) -> float:
        return self.tasks / self.instructions if self.instructions else 0.0

    def as_dict(self) -> dict:
        return {
            "instructions": self.instructions, "single_task": self.single_task, "multi_task": self.multi_task,
            "tasks": self.tasks, "arguments": self.arguments, "modifiers": self.modifiers,
            "tokens_per_instruction": {"mean": round(self.mean_tokens, 3), "max": self.max_tokens},
            "tasks_per_instruction": {"mean": round(self.mean_tasks, 3), "max": self.max_tasks,
                                      "histogram": {str(k): v for k, v in sorted(self.tasks_per_instruction.items())}},
            "max_arguments_per_task": self.max_arguments,
            "task_types": dict(sorted(self.task_types.items())),
            "argument_types": dict(sorted(self.argument_types.items())),
            "modifier_types": dict(sorted(self.modifier_types.items())),
            "grounding_labels": dict(sorted(self.grounding_labels.items())),
            "status": dict(sorted(self.status.items())),
        }


def compute_stats(instructions: Iterable[Instruction]) -> dict[str, SplitStats]:
    """Statistics per split (instructions without a split count as 'unsplit'), plus 'all'."""
    out: dict[str, SplitStats] = {}
    total = SplitStats()
    for ins in instructions:
        out.setdefault(ins.split or "unsplit", SplitStats()).add(ins)
        total.add(ins)
    out[ALL] = total
    return out


@dataclass(frozen=True)
class Difference:
    split: str
    what: str
    reference: int
    actual: int

    def __str__(self) -> str:
        d = self.actual - self.reference
        return f"{self.split} {self.what}: reference {self.reference}, corpus {self.actual} ({d:+d})"


def compare_with_reference(stats: dict[str, SplitStats], reference: dict) -> tuple[int, list[Difference]]:
    """Compare with a recipe's ``reference_statistics``: (number of figures checked, the differences)."""
    checked, diffs = 0, []
    for split, ref in reference.get("splits", {}).items():
        s = stats.get(split, SplitStats())
        for key in ("instructions", "single_task", "multi_task", "tasks"):
            if key in ref:
                checked += 1
                if getattr(s, key) != ref[key]:
                    diffs.append(Difference(split, key, ref[key], getattr(s, key)))
        for t, n in ref.get("task_types", {}).items():
            checked += 1
            if s.task_types.get(t, 0) != n:
                diffs.append(Difference(split, f"task type {t}", n, s.task_types.get(t, 0)))
    return checked, diffs

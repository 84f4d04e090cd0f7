"""The splitter on compact features: units → stratify → exact sizes → refine → overlap ceiling → report.

Nothing here reads or writes files; :mod:`.pipeline` does that. Everything is driven by one seeded
``random.Random`` and by corpus order, never by set or hash order, so equal inputs give equal splits.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field

from .features import Features
from .overlap import CEILING_MEASURES, NeighbourIndex, RepairResult, lower_overlap, measure_split
from .stratify import Placement
from .units import build_units

#: task types with fewer instances than this are reported but not held to the deviation target
MIN_SUPPORT = 50


@dataclass
class SplitResult:
    assignment: list[int]  # split index of every instruction, in corpus order
    report: dict = field(default_factory=dict)


def split_features(features: Features, names: tuple[str, ...], targets: tuple[int, ...], *, seed: int = 0,
                   ceilings: dict[str, float] | None = None, measure: str = "nn-jaccard",
                   refine_swaps: int = 2000, nn_exact_limit: int = 5000, nn_sample: int = 1000,
                   timings: dict[str, float] | None = None) -> SplitResult:
    """Split compact features; ``timings``, when given, receives the seconds each stage took."""
    if measure not in CEILING_MEASURES:
        raise ValueError(f"unknown overlap measure {measure!r}")
    clock = _Clock(timings)
    k = len(names)
    rng = random.Random(seed)
    units = build_units(features, k)
    clock("units")
    placement = Placement(features, units, targets, rng)
    placement.stratify()
    clock("stratify")
    placement.fix_sizes()
    swaps = placement.refine(max_swaps=refine_swaps)
    assignment = placement.assignment(features)
    clock("sizes+refine")

    index = NeighbourIndex(features.tokens, features.word_count, assignment, units.of_item) if k > 1 else None
    clock("overlap index")
    repairs: list[RepairResult] = []
    for name, ceiling in (ceilings or {}).items():
        s = names.index(name)
        repairs.append(lower_overlap(placement, assignment, features.tokens, index, s, name, measure, ceiling,
                                     seed=seed, exact_limit=nn_exact_limit, sample=nn_sample))
    clock("overlap ceilings")
    # a ceiling pass that moved nothing has already measured its split as it stands
    known = {r.split: r.final for r in repairs} if not any(r.swaps for r in repairs) else {}
    overlaps = [(known.get(names[j]) or measure_split(j, names[j], features.tokens, assignment, k, index,
                                                       seed=seed, exact_limit=nn_exact_limit,
                                                       sample=nn_sample)).as_dict()
                for j in range(k)] if index is not None else []
    clock("overlap measures")
    report = build_report(features, units, names, targets, assignment, seed=seed, refine_swaps=swaps,
                          overlaps=overlaps, repairs=[r.as_dict() for r in repairs], measure=measure)
    report["overlap"]["nn_exact_up_to"] = nn_exact_limit
    report["overlap"]["nn_sample"] = nn_sample
    clock("report")
    return SplitResult(assignment, report)


class _Clock:
    def __init__(self, timings: dict[str, float] | None):
        import time

        self.timings, self.now, self.last = timings, time.perf_counter, time.perf_counter()

    def __call__(self, stage: str) -> None:
        t = self.now()
        if self.timings is not None:
            self.timings[stage] = t - self.last
        self.last = t


def build_report(features: Features, units, names, targets, assignment, *, seed, refine_swaps, overlaps,
                 repairs, measure) -> dict:
    k = len(names)
    total = len(assignment)
    size = [0] * k
    for j in assignment:
        size[j] += 1
    n_labels = len(features.label_names)
    count = [[0] * k for _ in range(n_labels)]
    for labs, j in zip(features.labels, assignment):
        for lab in labs:
            count[lab][j] += 1
    ratio = [t / total if total else 0.0 for t in targets]

    labels = []
    for lab in sorted(range(n_labels), key=lambda x: features.label_names[x]):
        n = sum(count[lab])
        prevalence = n / total if total else 0.0
        per = []
        for j in range(k):
            of_split = round(count[lab][j] / size[j], 6) if size[j] else None  # an empty split has no shares
            of_label = count[lab][j] / n if n else 0.0
            per.append({"split": names[j], "count": count[lab][j],
                        "share_of_split": of_split, "target_share_of_split": round(prevalence, 6),
                        "share_of_label": round(of_label, 6), "target_share_of_label": round(ratio[j], 6)})
        labels.append({"label": features.label_names[lab], "instances": n, "splits": per})

    def largest(pred) -> dict:
        best = {"of_split": None, "of_label": None}
        for entry in labels:
            if not pred(entry):
                continue
            for p in entry["splits"]:
                for kind, actual, target in (("of_split", "share_of_split", "target_share_of_split"),
                                             ("of_label", "share_of_label", "target_share_of_label")):
                    if p[actual] is None:
                        continue
                    dev = abs(p[actual] - p[target])
                    if best[kind] is None or dev > best[kind]["deviation_pp"] / 100 + 1e-12:
                        best[kind] = {"label": entry["label"], "split": p["split"],
                                      "actual": p[actual], "target": p[target],
                                      "deviation_pp": round(100 * dev, 4)}
        return best

    is_task = lambda e: e["label"].startswith("task:")  # noqa: E731
    straddling = _straddling_links(features, assignment)
    multi_units = sum(1 for s in units.size if s > 1)
    largest_unit = max(units.size, default=0)
    return {
        "seed": seed,
        "instructions": total,
        "label_names": "task:<Type> task types; tasks:single/multi/none task count; arg:<Type>; corpus:<name>",
        "splits": [{"split": names[j], "target": targets[j], "instructions": size[j],
                    "target_share": round(ratio[j], 6), "share": round(size[j] / total, 6) if total else 0.0}
                   for j in range(k)],
        "labels": labels,
        "largest_deviation": {
            f"task_types_min_{MIN_SUPPORT}": largest(lambda e: is_task(e) and e["instances"] >= MIN_SUPPORT),
            "task_types": largest(is_task),
            "all_labels": largest(lambda e: True),
        },
        "leakage": {"units": len(units), "units_of_several_instructions": multi_units,
                    "instructions_in_such_units": sum(s for s in units.size if s > 1),
                    "largest_unit": largest_unit,
                    "largest_unit_share": round(largest_unit / total, 6) if total else 0.0,
                    "straddling_links": straddling, "straddling_kept_units": units.straddling_kept,
                    "identical_texts_in_several_splits": _straddling_texts(features, assignment)},
        "stratification": {"refine_swaps": refine_swaps},
        "overlap": {"measure": measure, "splits": overlaps, "ceilings": repairs},
    }


def _straddling_texts(features: Features, assignment: list[int]) -> int:
    """Normalised texts found in more than one split (0 unless text links were switched off or shortened)."""
    where: dict[int, int] = {}
    bad: set[int] = set()
    for text, j in zip(features.texts, assignment):
        if text:
            first = where.setdefault(text, j)
            if first != j:
                bad.add(text)
    return len(bad)


def _straddling_links(features: Features, assignment: list[int]) -> int:
    """Links (texts, groups) whose instructions sit in more than one split, checked independently of the units."""
    where: dict[int, int] = {}
    bad: set[int] = set()
    for links, j in zip(features.links, assignment):
        for key in links:
            first = where.setdefault(key, j)
            if first != j:
                bad.add(key)
    return len(bad)

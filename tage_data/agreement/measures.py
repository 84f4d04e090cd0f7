"""The agreement measures, as plain functions over counts and label codes.

* **F1 between two annotators** is symmetric: with ``m`` matched items, ``a`` and ``b`` items on each side,
  F1 = 2m / (a + b) (precision and recall of one against the other, either way round). Items are matched
  once each: *exact* is the multiset intersection, *relaxed* the largest one-to-one matching of items with
  equal labels and overlapping spans (an exact match is also a relaxed one, so relaxed >= exact).
* **Krippendorff's alpha** (nominal) from the coincidence matrix, any number of coders, missing values allowed.
  The ``krippendorff`` package is the reference (the tests check this function against it); it is not called
  here because it builds a units x values x values array — 3.8 GB for the tagE release's grounding layer
  (19,907 tokens, 155 labels), far more for the ALFRED queue — while this keeps memory linear in the units.
* **Cohen's kappa** for a pair, from the confusion matrix of their labels.

Each returns None where the figure is undefined (nothing to compare, or only one label ever used): a report
prints "–", not a made-up 0 or 1.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from .elements import Item, type_of


@dataclass
class Counts:
    """Items of one tier on each side of a pair, and how many match exactly and relaxed."""

    a: int = 0
    b: int = 0
    exact: int = 0
    relaxed: int = 0

    def add(self, other: "Counts") -> None:
        self.a += other.a
        self.b += other.b
        self.exact += other.exact
        self.relaxed += other.relaxed

    @property
    def f1_exact(self) -> float | None:
        return f1(self.exact, self.a, self.b)

    @property
    def f1_relaxed(self) -> float | None:
        return f1(self.relaxed, self.a, self.b)

    def as_dict(self) -> dict:
        return {"f1_exact": _round(self.f1_exact), "f1_relaxed": _round(self.f1_relaxed),
                "exact": self.exact, "relaxed": self.relaxed, "a": self.a, "b": self.b}


def f1(matched: int, a: int, b: int) -> float | None:
    return 2 * matched / (a + b) if a + b else None


def _round(x: float | None) -> float | None:
    return None if x is None else round(x, 4)


def _overlap(x: tuple[tuple[int, int], ...], y: tuple[tuple[int, int], ...]) -> bool:
    return all(s[0] <= t[1] and t[0] <= s[1] for s, t in zip(x, y))


def _max_matching(left: Sequence[tuple], right: Sequence[tuple]) -> int:
    """Size of the largest one-to-one matching of overlapping span tuples (Kuhn's augmenting paths; an
    instruction's items of one label are a handful)."""
    owner: list[int | None] = [None] * len(right)
    edges = [[j for j, r in enumerate(right) if _overlap(lf, r)] for lf in left]

    def augment(i: int, seen: set[int]) -> bool:
        for j in edges[i]:
            if j not in seen:
                seen.add(j)
                if owner[j] is None or augment(owner[j], seen):
                    owner[j] = i
                    return True
        return False

    return sum(augment(i, set()) for i in range(len(left)))


_TYPE_KEY = {"task": lambda item: item[0][0], "argument": lambda item: item[0][1],
             "grounded": lambda item: item[0][1], "modifier": lambda item: item[0][1]}  # elements.type_of, unrolled


def compare_items(tier: str, a: tuple[Item, ...], b: tuple[Item, ...], total: Counts,
                  per_type: dict[str, Counts] | None = None) -> int:
    """Add one instruction's counts for one tier to ``total`` (and to ``per_type``, keyed by
    :func:`~tage_data.agreement.elements.type_of`); returns the number of items not matched exactly."""
    if a is b or a == b:  # the usual case: no matching to do
        n = len(a)
        total.a += n
        total.b += n
        total.exact += n
        total.relaxed += n
        if per_type is not None and a:
            for type_, k in Counter(map(_TYPE_KEY[tier], a)).items():
                c = per_type.get(type_) or per_type.setdefault(type_, Counts())
                c.a += k
                c.b += k
                c.exact += k
                c.relaxed += k
        return 0
    groups: dict[tuple[str, ...], tuple[list, list]] = defaultdict(lambda: ([], []))
    for item in a:
        groups[item[0]][0].append(item[1])
    for item in b:
        groups[item[0]][1].append(item[1])
    unmatched = 0
    for labels, (sa, sb) in groups.items():
        exact = sum(min(sa.count(s), sb.count(s)) for s in set(sa))
        relaxed = exact if exact == min(len(sa), len(sb)) else _max_matching(sa, sb)
        c = Counts(len(sa), len(sb), exact, relaxed)
        total.add(c)
        unmatched += len(sa) + len(sb) - 2 * exact
        if per_type is not None:
            per_type.setdefault(type_of(tier, (labels, ())), Counts()).add(c)
    return unmatched


def nominal_alpha(codes: np.ndarray) -> float | None:
    """Krippendorff's alpha, nominal, of a (coders x units) array of label codes, -1 where a coder gave none.

    alpha = 1 - (n - 1) * D_o / D_e over the coincidence matrix o of the pairable units (those with two
    values or more): n = sum(o), D_o = the off-diagonal sum of o, D_e = sum over c != k of n_c * n_k."""
    codes = np.asarray(codes, dtype=np.int64)
    if codes.ndim != 2 or codes.shape[1] == 0:
        return None
    present = codes >= 0
    m = present.sum(axis=0)
    pairable = m >= 2
    codes, present, m = codes[:, pairable], present[:, pairable], m[pairable]
    if codes.shape[1] == 0:
        return None
    v = int(codes.max()) + 1
    weight = 1.0 / (m - 1)
    o = np.zeros(v * v)
    for i in range(codes.shape[0]):
        for j in range(codes.shape[0]):
            if i != j:
                both = present[i] & present[j]
                o += np.bincount(codes[i, both] * v + codes[j, both], weights=weight[both], minlength=v * v)
    o = o.reshape(v, v)
    n_c = o.sum(axis=0)
    n = n_c.sum()
    expected = n * n - float((n_c ** 2).sum())
    if expected <= 0:
        return None
    observed = n - float(np.trace(o))
    return float(1 - (n - 1) * observed / expected)


def cohen_kappa(a: np.ndarray, b: np.ndarray) -> float | None:
    """Cohen's kappa of two equally long arrays of label codes: (p_o - p_e) / (1 - p_e), computed on the counts
    (N * agreed - sum of row x column marginals) / (N^2 - that sum), so identical labels give exactly 1."""
    a, b = np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)
    if a.size == 0:
        return None
    v = int(max(a.max(), b.max())) + 1
    confusion = np.bincount(a * v + b, minlength=v * v).reshape(v, v)
    n, agreed = int(a.size), int(np.trace(confusion))
    chance = int(confusion.sum(axis=1) @ confusion.sum(axis=0))
    if chance >= n * n:
        return None
    return (n * agreed - chance) / (n * n - chance)


class Codebook(dict):
    """Label -> small integer code, ``O`` always 0 (so a missing layer is all-``O`` without a lookup)."""

    def __init__(self) -> None:
        super().__init__(O=0)

    def __missing__(self, label: str) -> int:
        code = self[label] = len(self)
        return code

    def encode(self, labels: Iterable[str]) -> tuple[int, ...]:
        return tuple(map(self.__getitem__, labels))

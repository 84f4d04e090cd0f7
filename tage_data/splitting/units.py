"""Leakage units: the sets of instructions that must land in the same split.

Two instructions are in one unit when they share a link — the same text (by :func:`tage_data.text.identity_key`,
the key of the validator's TG801-TG803), or the same provenance group (ALFRED trial, HuRIC example, …) — and
units are closed under that relation (union-find), so a chain "a shares a text with b, b shares a trial with c"
puts a, b and c together. The splitter only ever places
whole units, which is what makes "never straddle" hold by construction.
"""

from __future__ import annotations

from dataclasses import dataclass

from .features import Features


@dataclass
class Units:
    of_item: list[int]  # unit id of every instruction
    size: list[int]  # instructions per unit
    labels: list[tuple[tuple[int, int], ...]]  # (label id, instructions carrying it), sorted by label id
    pinned: list[int]  # split a unit must go to (it holds kept instructions), or -1 when free
    straddling_kept: int  # units whose kept instructions already sit in more than one split

    def __len__(self) -> int:
        return len(self.size)

    def signature(self, u: int) -> tuple:
        """Units with equal signatures can be swapped without changing any split's size or label counts."""
        return (self.size[u], self.labels[u])


def build_units(features: Features, n_splits: int) -> Units:
    n = len(features)
    parent = list(range(n))

    def find(x: int) -> int:
        root = x
        while parent[root] != root:
            root = parent[root]
        while parent[x] != root:  # path compression keeps later finds O(1)
            parent[x], x = root, parent[x]
        return root

    first: dict[int, int] = {}
    for i, links in enumerate(features.links):
        for key in links:
            j = first.setdefault(key, i)
            if j != i:
                a, b = find(i), find(j)
                if a != b:  # the smaller index becomes the root, so unit ids follow corpus order
                    if a < b:
                        parent[b] = a
                    else:
                        parent[a] = b

    unit_of_root: dict[int, int] = {}
    of_item = [0] * n
    for i in range(n):
        r = find(i)
        u = unit_of_root.get(r)
        if u is None:
            u = unit_of_root[r] = len(unit_of_root)
        of_item[i] = u

    n_units = len(unit_of_root)
    size = [0] * n_units
    for u in of_item:
        size[u] += 1
    # Most units are single instructions with one of few label combinations: share those tuples.
    shared: dict[tuple[int, ...], tuple[tuple[int, int], ...]] = {}
    labels: list = [()] * n_units
    grouped: dict[int, dict[int, int]] = {}
    kept_counts: dict[int, list[int]] = {}
    for i, u in enumerate(of_item):
        labs = features.labels[i]
        if size[u] == 1:
            t = shared.get(labs)
            if t is None:
                t = shared[labs] = tuple((lab, 1) for lab in labs)
            labels[u] = t
        else:
            d = grouped.setdefault(u, {})
            for lab in labs:
                d[lab] = d.get(lab, 0) + 1
        k = features.kept[i]
        if k >= 0:
            kept_counts.setdefault(u, [0] * n_splits)[k] += 1
    for u, d in grouped.items():
        labels[u] = tuple(sorted(d.items()))

    pinned = [-1] * n_units
    straddling = 0
    for u, counts in kept_counts.items():
        # the split holding most of the unit's kept instructions takes its new ones (lowest index on ties)
        pinned[u] = max(range(n_splits), key=lambda j: (counts[j], -j))
        straddling += sum(1 for c in counts if c) > 1
    return Units(of_item, size, labels, pinned, straddling)

"""Multi-label iterative stratification over leakage units (Sechidis, Tsoumakas & Vlahavas, ECML-PKDD 2011).

The algorithm, as in the paper, with two changes that units and kept data need:

1. Every split j has a desired size c_j and, for every label l, a desired count c_j^l = r_j · |D^l|
   (r_j its share of the corpus, |D^l| the instructions carrying l). Kept instructions are placed first and
   subtracted from both.
2. Repeatedly take the label with the fewest instances still unplaced (rare labels first, because they are the
   hardest to spread), and place each unplaced unit carrying it into the split that wants that label most
   (ties: the split that wants the most instructions; then a seeded coin). A unit counts with the number of its
   instructions carrying each label; units of several instructions go first, singletons after, in a seeded
   random order.

Sechidis's method only nudges sizes through the tie-break, so two deterministic clean-up passes follow:
``fix_sizes`` moves units from splits over their target size to splits under it until every size is exact
(or no unit fits), and ``refine`` swaps pairs of equally sized units between splits while that lowers

    Σ_l Σ_j (n_j^l − c_j^l)² · (1/|D^l|² + 1/c_j²)

i.e. the squared deviation of label l's share *of its instances* sent to split j plus the squared deviation of
its share *of split j*; both are what the report shows. Neither pass touches pinned (kept) units.
"""

from __future__ import annotations

import random

from .features import Features
from .units import Units


class Placement:
    """Where every unit is, with the running counts the passes need."""

    def __init__(self, features: Features, units: Units, targets: tuple[int, ...], rng: random.Random):
        self.units = units
        self.k = len(targets)
        self.targets = targets
        self.rng = rng
        n_labels = len(features.label_names)
        self.total = sum(targets)
        self.label_total = [0] * n_labels
        for labs in features.labels:
            for lab in labs:
                self.label_total[lab] += 1
        self.want = [[self.label_total[lab] * t / self.total if self.total else 0.0 for t in targets]
                     for lab in range(n_labels)]
        self.weight = [[1.0 / max(self.label_total[lab], 1) ** 2 + 1.0 / max(t, 1) ** 2 for t in targets]
                       for lab in range(n_labels)]
        self.split_of = list(units.pinned)
        self.size = [0] * self.k
        self.count = [[0] * self.k for _ in range(n_labels)]
        # kept instructions count where they are, the rest of a pinned unit where the unit goes
        for i, u in enumerate(units.of_item):
            j = features.kept[i] if features.kept[i] >= 0 else units.pinned[u]
            if j >= 0:
                self.size[j] += 1
                for lab in features.labels[i]:
                    self.count[lab][j] += 1
        self.free = [u for u in range(len(units)) if units.pinned[u] < 0]

    # -- bookkeeping -------------------------------------------------------------------------------------
    def place(self, u: int, j: int) -> None:
        old = self.split_of[u]
        s = self.units.size[u]
        if old >= 0:
            self.size[old] -= s
            for lab, c in self.units.labels[u]:
                self.count[lab][old] -= c
        self.split_of[u] = j
        self.size[j] += s
        for lab, c in self.units.labels[u]:
            self.count[lab][j] += c

    def swap_delta(self, moves: list[tuple[int, int]]) -> float:
        """Change of the objective if each (unit, to-split) in ``moves`` were applied together."""
        change: dict[tuple[int, int], int] = {}
        for u, to in moves:
            frm = self.split_of[u]
            for lab, c in self.units.labels[u]:
                change[lab, frm] = change.get((lab, frm), 0) - c
                change[lab, to] = change.get((lab, to), 0) + c
        delta = 0.0
        for (lab, j), dc in change.items():
            if dc:
                d = self.count[lab][j] - self.want[lab][j]
                delta += ((d + dc) ** 2 - d * d) * self.weight[lab][j]
        return delta

    def objective(self) -> float:
        return sum((self.count[lab][j] - self.want[lab][j]) ** 2 * self.weight[lab][j]
                   for lab in range(len(self.count)) for j in range(self.k))

    # -- Sechidis ------------------------------------------------------------------------------------------
    def stratify(self) -> None:
        units, rng = self.units, self.rng
        order = list(self.free)
        rng.shuffle(order)
        order.sort(key=lambda u: -units.size[u])  # stable: groups first, each size class in seeded order
        by_label: list[list[int]] = [[] for _ in self.label_total]
        remaining = [0] * len(self.label_total)
        unlabelled = []
        for u in order:
            if not units.labels[u]:
                unlabelled.append(u)
            for lab, c in units.labels[u]:
                by_label[lab].append(u)
                remaining[lab] += c
        desire_size = [t - s for t, s in zip(self.targets, self.size)]
        desire = [[w - c for w, c in zip(wl, cl)] for wl, cl in zip(self.want, self.count)]
        placed = [False] * len(units)
        k = range(self.k)
        active = {lab for lab, r in enumerate(remaining) if r > 0}
        while active:
            lab = min(active, key=lambda x: (remaining[x], x))
            active.discard(lab)
            want_l = desire[lab]
            for u in by_label[lab]:
                if placed[u]:
                    continue
                best = max(want_l)
                cands = [j for j in k if want_l[j] == best]
                if len(cands) > 1:
                    top = max(desire_size[j] for j in cands)
                    cands = [j for j in cands if desire_size[j] == top]
                j = cands[0] if len(cands) == 1 else cands[rng.randrange(len(cands))]
                placed[u] = True
                self.split_of[u] = j
                s = units.size[u]
                self.size[j] += s
                desire_size[j] -= s
                for lab2, c in units.labels[u]:
                    self.count[lab2][j] += c
                    desire[lab2][j] -= c
                    remaining[lab2] -= c
        for u in unlabelled:
            j = max(k, key=lambda x: (desire_size[x], -x))
            self.split_of[u] = j
            self.size[j] += units.size[u]
            desire_size[j] -= units.size[u]

    # -- clean-up passes ---------------------------------------------------------------------------------
    def _sample(self, pool: list[int], accept, tries: int, want: int) -> list[int]:
        """Up to ``want`` distinct units of ``pool`` that ``accept``, by seeded rejection sampling."""
        out: list[int] = []
        seen: set[int] = set()
        if len(pool) <= tries:  # small pool: look at all of it, in seeded order
            return [u for u in self.rng.sample(pool, len(pool)) if accept(u)][:want]
        for _ in range(tries):
            u = pool[self.rng.randrange(len(pool))]
            if u not in seen and accept(u):
                seen.add(u)
                out.append(u)
                if len(out) >= want:
                    break
        return out

    def fix_sizes(self, candidates: int = 64) -> None:
        units = self.units
        for _ in range(len(self.free) + 1):
            over = [j for j in range(self.k) if self.size[j] > self.targets[j]]
            under = [j for j in range(self.k) if self.size[j] < self.targets[j]]
            if not over or not under:
                return
            best = None
            for a in over:
                excess = self.size[a] - self.targets[a]
                for b in under:
                    room = min(excess, self.targets[b] - self.size[b])
                    pool = self._sample(self.free, lambda u: self.split_of[u] == a and units.size[u] <= room,
                                        tries=candidates * 50, want=candidates)
                    for u in pool:
                        d = self.swap_delta([(u, b)])
                        if best is None or d < best[0]:
                            best = (d, u, b)
            if best is None:
                return  # nothing small enough to move: sizes stay off, and the report says by how much
            self.place(best[1], best[2])

    def refine(self, max_swaps: int = 2000, candidates: int = 24) -> int:
        """Swap equally sized units while the objective falls; returns the number of swaps made."""
        units = self.units
        by_size: dict[int, list[int]] = {}
        for u in self.free:
            by_size.setdefault(units.size[u], []).append(u)
        by_label_free: list[list[int]] = [[] for _ in self.label_total]
        for u in self.free:
            for lab, _ in units.labels[u]:
                by_label_free[lab].append(u)
        stuck: set[tuple[int, int]] = set()
        swaps = 0
        while swaps < max_swaps:
            worst = self._worst_deviation(stuck)
            if worst is None:
                break
            lab, j = worst
            too_many = self.count[lab][j] > self.want[lab][j]
            # move an instance of the label out of j (too many), or into j (too few)
            src_pool = by_label_free[lab]
            best = None
            if too_many:
                outs = self._sample(src_pool, lambda u: self.split_of[u] == j, candidates * 40, candidates)
                for u in outs:
                    same = by_size[units.size[u]]
                    ins = self._sample(same, lambda v: self.split_of[v] != j, candidates * 10, candidates)
                    for v in ins:
                        d = self.swap_delta([(u, self.split_of[v]), (v, j)])
                        if best is None or d < best[0]:
                            best = (d, u, v)
            else:
                ins = self._sample(src_pool, lambda u: self.split_of[u] != j, candidates * 40, candidates)
                for u in ins:
                    same = by_size[units.size[u]]
                    outs = self._sample(same, lambda v: self.split_of[v] == j, candidates * 10, candidates)
                    for v in outs:
                        d = self.swap_delta([(u, j), (v, self.split_of[u])])
                        if best is None or d < best[0]:
                            best = (d, u, v)
            if best is None or best[0] >= -1e-12:
                stuck.add(worst)
                continue
            _, u, v = best
            ju, jv = self.split_of[u], self.split_of[v]
            self.place(u, jv)
            self.place(v, ju)
            swaps += 1
            stuck.clear()
        return swaps

    def _worst_deviation(self, stuck: set[tuple[int, int]]) -> tuple[int, int] | None:
        """The (label, split) furthest from its target that can still improve, or None when all are close.

        "Close" means within one instruction of the target count, or within 0.05 percentage points on both
        shares: nothing a swap could do would show in the report."""
        worst, score = None, 0.0
        for lab, counts in enumerate(self.count):
            total = self.label_total[lab]
            for j in range(self.k):
                d = abs(counts[j] - self.want[lab][j])
                if d <= 1.0:
                    continue
                if d / max(total, 1) < 5e-4 and d / max(self.targets[j], 1) < 5e-4:
                    continue
                s = d * d * self.weight[lab][j]
                if s > score and (lab, j) not in stuck:
                    worst, score = (lab, j), s
        return worst

    def assignment(self, features: Features) -> list[int]:
        """The split of every instruction (kept ones where they were)."""
        of_item = self.units.of_item
        return [k if k >= 0 else self.split_of[of_item[i]] for i, k in enumerate(features.kept)]

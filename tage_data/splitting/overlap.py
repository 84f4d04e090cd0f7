"""Lexical overlap of one split with the others, and the pass that lowers it by moving whole units.

Words are the normalised tokens (case-folded, punctuation removed) and every instruction is a *set* of them.
For a split S against the rest R (the union of the other splits):

``nn-jaccard``
    mean over S's instructions x of max over R's instructions y of |x ∩ y| / |x ∪ y| (0 for an empty x):
    how close, on average, a test instruction's nearest training neighbour is. Computed exactly with an
    inverted index searched rarest word first: once k of x's n words have been scanned, an instruction not
    met yet shares at most n − k words with x, so its Jaccard is at most (n − k)/n and the search stops as soon
    as that bound is no better than the best found; candidates are also skipped by the length bound
    min(|x|,|y|)/max(|x|,|y|). Above ``exact_limit`` instructions in S the mean is taken over a seeded
    uniform sample of ``sample`` of them (each still searched exactly), and the report gives the Hoeffding
    bound ε = sqrt(ln(2/δ) / 2m) with δ = 0.05: the true mean lies within ±ε of the estimate with 95 %
    probability (values lie in [0, 1]).
``type-coverage``
    |V(S) ∩ V(R)| / |V(S)|: the share of S's word types also seen in R (exact).
``token-coverage``
    the share of S's (instruction, word type) pairs whose word is seen in R (exact; reported only — on
    instruction corpora it is far higher than the other two and no split can push it down much).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

MEASURES = {
    "nn-jaccard": "mean nearest-neighbour token Jaccard with the other splits",
    "type-coverage": "share of the split's word types seen in the other splits",
    "token-coverage": "share of the split's word occurrences (per instruction) seen in the other splits",
}
CEILING_MEASURES = ("nn-jaccard", "type-coverage")


@dataclass
class OverlapValue:
    split: str
    nn_jaccard: float
    nn_error: float  # ± bound at 95 % (0 when exact)
    nn_sampled: int  # instructions the mean was taken over
    type_coverage: float
    token_coverage: float
    instructions: int

    def value(self, measure: str) -> float:
        return {"nn-jaccard": self.nn_jaccard, "type-coverage": self.type_coverage,
                "token-coverage": self.token_coverage}[measure]

    def as_dict(self) -> dict:
        return {"split": self.split, "instructions": self.instructions,
                "nn_jaccard": round(self.nn_jaccard, 6), "nn_jaccard_error_95": round(self.nn_error, 6),
                "nn_jaccard_over": self.nn_sampled, "type_coverage": round(self.type_coverage, 6),
                "token_coverage": round(self.token_coverage, 6)}


def hoeffding(m: int, delta: float = 0.05) -> float:
    return math.sqrt(math.log(2 / delta) / (2 * m)) if m else 1.0


class NeighbourIndex:
    """Inverted index (word id → instructions) over all instructions; split filters are applied per query."""

    def __init__(self, tokens: list[tuple[int, ...]], word_count: int):
        postings: list[list[int]] = [[] for _ in range(word_count)]
        for i, words in enumerate(tokens):
            for w in words:
                postings[w].append(i)
        self.postings = postings
        self.tokens = tokens

    def nearest(self, query: tuple[int, ...], split_of: list[int], skip_split: int,
                unit_of: list[int] | None = None, skip_unit: int = -1) -> float:
        """Highest Jaccard of ``query`` with an instruction outside ``skip_split`` (and outside ``skip_unit``)."""
        n = len(query)
        if n == 0:
            return 0.0
        postings, tokens = self.postings, self.tokens
        qs = set(query)
        seen: set[int] = set()
        best = 0.0
        for k, w in enumerate(sorted(query, key=lambda x: len(postings[x]))):
            if (n - k) / n <= best:
                break
            for c in postings[w]:
                if c in seen:
                    continue
                seen.add(c)
                if split_of[c] == skip_split or (unit_of is not None and unit_of[c] == skip_unit):
                    continue
                m = len(tokens[c])
                if (m if m < n else n) <= best * (m if m > n else n):
                    continue
                inter = len(qs.intersection(tokens[c]))
                j = inter / (n + m - inter)
                if j > best:
                    best = j
                    if best >= 1.0:
                        return 1.0
        return best


def measure_split(s: int, name: str, tokens: list[tuple[int, ...]], split_of: list[int], k: int,
                  index: NeighbourIndex, *, seed: int, exact_limit: int = 20000, sample: int = 2000) -> OverlapValue:
    members = [i for i, j in enumerate(split_of) if j == s]
    vocab: list[set[int]] = [set() for _ in range(k)]
    for i, j in enumerate(split_of):
        vocab[j].update(tokens[i])
    rest: set[int] = set()
    for j in range(k):
        if j != s:
            rest |= vocab[j]
    own = vocab[s]
    type_cov = len(own & rest) / len(own) if own else 0.0
    pairs = sum(len(tokens[i]) for i in members)
    seen_pairs = sum(len(rest.intersection(tokens[i])) for i in members)
    token_cov = seen_pairs / pairs if pairs else 0.0
    if len(members) > exact_limit:
        queries = sorted(random.Random(f"{seed}|nn|{name}").sample(members, sample))
        err = hoeffding(len(queries))
    else:
        queries, err = members, 0.0
    nn = (sum(index.nearest(tokens[i], split_of, s) for i in queries) / len(queries)) if queries else 0.0
    return OverlapValue(name, nn, err, len(queries), type_cov, token_cov, len(members))


@dataclass
class RepairResult:
    split: str
    measure: str
    ceiling: float
    before: float
    after: float
    swaps: int
    met: bool

    @property
    def missed_by(self) -> float:
        return max(0.0, self.after - self.ceiling)

    def as_dict(self) -> dict:
        return {"split": self.split, "measure": self.measure, "ceiling": self.ceiling,
                "before": round(self.before, 6), "after": round(self.after, 6), "swaps": self.swaps,
                "met": self.met, "missed_by": round(self.missed_by, 6)}


def lower_overlap(placement, split_of: list[int], tokens: list[tuple[int, ...]], index: NeighbourIndex,
                  s: int, name: str, measure: str, ceiling: float, *, seed: int, pool: int = 4000,
                  rounds: int = 12, exact_limit: int = 20000, sample: int = 2000) -> RepairResult:
    """Swap units between split ``s`` and the others until ``measure`` of ``s`` is at most ``ceiling``.

    Only units with the same signature (size and label counts) are swapped, so every split keeps its size and
    every label count exactly: stratification is untouched. Each round scores candidate units, pairs the most
    overlapping units of ``s`` with the least overlapping units elsewhere, applies the best pairs and
    re-measures; a round that does not lower the measure is undone and retried with half as many swaps.
    ``split_of`` (the split of every instruction) is updated in place.
    """
    units = placement.units
    k = placement.k

    def current() -> float:
        return measure_split(s, name, tokens, split_of, k, index, seed=seed, exact_limit=exact_limit,
                             sample=sample).value(measure)

    before = value = current()
    swaps = 0
    if value <= ceiling:
        return RepairResult(name, measure, ceiling, before, value, 0, True)
    rng = random.Random(f"{seed}|overlap|{name}")
    members: dict[int, list[int]] = {}
    for i, u in enumerate(units.of_item):
        if units.pinned[u] < 0:
            members.setdefault(u, []).append(i)
    batch = None
    for _ in range(rounds):
        inside = [u for u in placement.free if placement.split_of[u] == s]
        outside = [u for u in placement.free if placement.split_of[u] != s]
        if len(inside) > pool:
            inside = rng.sample(inside, pool)
        if len(outside) > pool:
            outside = rng.sample(outside, pool)
        pairs = _pairs(placement, inside, outside, members, split_of, tokens, index, s, measure)
        if not pairs:
            break
        if batch is None:  # first guess: as many swaps as the estimated gains need, with a margin
            need = (value - ceiling) * (sum(1 for j in split_of if j == s) if measure == "nn-jaccard" else 1)
            total, batch = 0.0, 0
            for gain, _, _ in pairs:
                total += gain
                batch += 1
                if total >= 1.25 * need:
                    break
        chosen = pairs[:batch]
        for _, u, v in chosen:
            _swap(placement, split_of, members, u, v)
        new = current()
        if new < value:
            value, swaps = new, swaps + len(chosen)
            if value <= ceiling:
                break
            batch = None
        else:
            for _, u, v in reversed(chosen):
                _swap(placement, split_of, members, u, v)
            batch //= 2
            if batch == 0:
                break
    return RepairResult(name, measure, ceiling, before, value, swaps, value <= ceiling)


def _swap(placement, split_of: list[int], members: dict[int, list[int]], u: int, v: int) -> None:
    ju, jv = placement.split_of[u], placement.split_of[v]
    placement.place(u, jv)
    placement.place(v, ju)
    for i in members[u]:
        split_of[i] = jv
    for i in members[v]:
        split_of[i] = ju


def _pairs(placement, inside, outside, members, split_of, tokens, index, s, measure):
    """(estimated gain, unit in s, unit elsewhere) for swappable pairs, best first."""
    units = placement.units
    if measure == "nn-jaccard":
        # a unit of s contributes its instructions' nearest-neighbour similarity; a unit from elsewhere would
        # contribute about its similarity to the rest without itself
        out_score = {u: sum(index.nearest(tokens[i], split_of, s) for i in members[u]) for u in inside}
        in_score = {v: sum(index.nearest(tokens[i], split_of, s, units.of_item, v) for i in members[v])
                    for v in outside}
    else:
        in_s: dict[int, int] = {}
        in_r: dict[int, int] = {}
        for i, j in enumerate(split_of):
            target = in_s if j == s else in_r
            for w in tokens[i]:
                target[w] = target.get(w, 0) + 1
        n_s = len(in_s)
        shared = sum(1 for w in in_s if w in in_r)

        def words(u):
            out: dict[int, int] = {}
            for i in members[u]:
                for w in tokens[i]:
                    out[w] = out.get(w, 0) + 1
            return out

        def coverage_after(leaving: dict[int, int], entering: dict[int, int]) -> float:
            # exact coverage after moving `leaving` out of s and `entering` into s, touching only their words
            sh, ns = shared, n_s
            for w in set(leaving) | set(entering):
                cs, cr = in_s.get(w, 0), in_r.get(w, 0)
                was_s, was_sh = cs > 0, cs > 0 and cr > 0
                dl, de = leaving.get(w, 0), entering.get(w, 0)
                cs2, cr2 = cs - dl + de, cr + dl - de
                ns += (cs2 > 0) - was_s
                sh += (cs2 > 0 and cr2 > 0) - was_sh
            return sh / ns if ns else 0.0

        base = shared / n_s if n_s else 0.0
        out_words = {u: words(u) for u in inside}
        in_words = {v: words(v) for v in outside}
        out_score = {u: base - coverage_after(out_words[u], {}) for u in inside}
        in_score = {v: coverage_after({}, in_words[v]) - base for v in outside}
    by_sig: dict[tuple, list[list[int]]] = {}
    for u in inside:
        by_sig.setdefault(units.signature(u), [[], []])[0].append(u)
    for v in outside:
        by_sig.setdefault(units.signature(v), [[], []])[1].append(v)
    pairs = []
    for ins, outs in by_sig.values():
        if not ins or not outs:
            continue
        ins.sort(key=lambda u: (-out_score[u], u))
        outs.sort(key=lambda v: (in_score[v], v))
        for u, v in zip(ins, outs):
            gain = out_score[u] - in_score[v]
            if gain <= 0:
                break
            pairs.append((gain, u, v))
    pairs.sort(key=lambda p: (-p[0], p[1], p[2]))
    return pairs

"""Lexical overlap of one split with the others, and the pass that lowers it by moving whole units.

Words are those of the instruction's identity key (:func:`tage_data.text.identity_key`: case-folded, punctuation
and hyphens read as spaces) and every instruction is a *set* of them.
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
    nn_error: float  # Hoeffding ± bound at 95 % (0 when exact)
    nn_se: float  # standard error of the sampled mean (0 when exact)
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
                "nn_jaccard_se": round(self.nn_se, 6), "nn_jaccard_over": self.nn_sampled, "type_coverage": round(self.type_coverage, 6),
                "token_coverage": round(self.token_coverage, 6)}


def hoeffding(m: int, delta: float = 0.05) -> float:
    return math.sqrt(math.log(2 / delta) / (2 * m)) if m else 1.0


class NeighbourIndex:
    """Inverted index (word id → instructions) over all instructions; split filters are applied per query.

    Two interchangeable engines give identical numbers: a pure-Python search (rarest word first, with the
    bounds above) and, when numpy is installed and the corpus is large, a vectorised one that counts every
    instruction's shared words at once (``bincount`` over the query words' postings). The vectorised engine
    is what keeps a million-instruction corpus fast when nearest neighbours are far apart, where the bounds
    prune little.
    """

    VECTOR_MIN = 20000  # below this many instructions the Python search is as fast

    def __init__(self, tokens: list[tuple[int, ...]], word_count: int, split_of: list[int],
                 unit_of: list[int] | None = None, *, engine: str = "auto"):
        self.tokens = tokens
        self.split_of = split_of  # shared with the caller, who reports moves through moved()
        self.unit_of = unit_of
        self._np = None
        if engine in ("auto", "numpy") and (engine == "numpy" or len(tokens) >= self.VECTOR_MIN):
            try:
                import numpy
            except ImportError:  # numpy is optional: fall back to the Python engine
                if engine == "numpy":
                    raise
            else:
                self._np = numpy
                self._build_vectors(word_count)
                return
        postings: list[list[int]] = [[] for _ in range(word_count)]
        for i, words in enumerate(tokens):
            for w in words:
                postings[w].append(i)
        self.postings = postings

    def _build_vectors(self, word_count: int) -> None:
        np = self._np
        from itertools import chain

        lengths = np.fromiter(map(len, self.tokens), dtype=np.int64, count=len(self.tokens))
        words = np.fromiter(chain.from_iterable(self.tokens), dtype=np.int64, count=int(lengths.sum()))
        items = np.repeat(np.arange(len(self.tokens), dtype=np.int64), lengths)
        self._words = words  # every instruction's words, instruction after instruction (CSR)
        self._indptr = np.concatenate(([0], np.cumsum(lengths)[:-1])).astype(np.int64)
        self._qmask = np.zeros(word_count, dtype=bool)
        order = np.argsort(words, kind="stable")
        self._post = items[order].astype(np.int32)
        self._post_words = words[order].astype(np.int32)
        self._start = np.zeros(word_count + 1, dtype=np.int64)
        np.cumsum(np.bincount(words, minlength=word_count), out=self._start[1:])
        self._word_count = word_count
        self._rest: tuple | None = None  # (split, postings without it, their starts): queries come split by split
        self._lengths = lengths
        self._split = np.asarray(self.split_of, dtype=np.int64)
        self._unit = np.asarray(self.unit_of, dtype=np.int64) if self.unit_of is not None else None

    def moved(self, items: list[int], split: int) -> None:
        """Tell the index that ``items`` now sit in ``split`` (the caller has updated ``split_of`` itself)."""
        if self._np is not None:
            self._split[items] = split
            self._rest = None

    def nearest(self, query: tuple[int, ...], skip_split: int, skip_unit: int = -1) -> float:
        """Highest Jaccard of ``query`` with an instruction outside ``skip_split`` (and outside ``skip_unit``)."""
        n = len(query)
        if n == 0:
            return 0.0
        if self._np is not None:
            return self._nearest_vector(query, skip_split, skip_unit)
        postings, tokens, split_of, unit_of = self.postings, self.tokens, self.split_of, self.unit_of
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
                if split_of[c] == skip_split or (skip_unit >= 0 and unit_of[c] == skip_unit):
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

    def _nearest_vector(self, query, skip_split, skip_unit) -> float:
        """The same search, vectorised, in two stages so that the commonest words are rarely scanned.

        1. Exact Jaccard of the instructions sharing one of the query's two rarest words: a first best b.
        2. Unseen instructions that share none of the query's k rarest words have Jaccard ≤ (n − k)/n, so
           only the k = ⌈n(1 − b)⌉ rarest words need scanning. Their postings give each candidate's shared
           count i over those words, hence a lower bound i/(n+m−i) and, allowing up to s = n − k more shared
           words, an upper bound; only candidates whose upper bound reaches the best lower bound are scored
           exactly (by reading their own words).
        """
        np = self._np
        start, post = self._postings_without(skip_split)
        q = sorted(query, key=lambda w: (start[w + 1] - start[w], w))
        n = len(q)
        qmask = self._qmask
        qmask[list(q)] = True
        try:
            best = self._exact_best(self._candidates(q[:2], start, post)[0], n, skip_unit)
            k = n if best <= 0 else max(2, math.ceil(n * (1 - best) - 1e-9))
            if k <= 2:
                return best
            ids, inter = self._candidates(q[:k], start, post)
            if skip_unit >= 0:
                keep = self._unit[ids] != skip_unit
                ids, inter = ids[keep], inter[keep]
            if not len(ids):
                return best
            m = self._lengths[ids]
            lower = inter / (n + m - inter)
            best = max(best, float(lower.max()))
            if k < n:
                extra = np.minimum(n - k, m - inter)
                upper = (inter + extra) / (n + m - inter - extra)
                unsure = ids[(upper >= best) & (extra > 0)]
                if len(unsure):
                    best = max(best, self._exact_best(unsure, n, -1))
            return best
        finally:
            qmask[list(q)] = False

    def _postings_without(self, split: int):
        """Postings restricted to instructions outside ``split`` (made once per split, dropped on moves)."""
        if split < 0:
            return self._start, self._post
        if self._rest is None or self._rest[0] != split:
            np = self._np
            keep = self._split[self._post] != split
            start = np.zeros(self._word_count + 1, dtype=np.int64)
            np.cumsum(np.bincount(self._post_words[keep], minlength=self._word_count), out=start[1:])
            self._rest = (split, start, self._post[keep])
        return self._rest[1], self._rest[2]

    def _candidates(self, words, start, post):
        """Instructions holding any of ``words``, with how many of them each holds.

        Each posting list is sorted, so a stable sort of their concatenation is a cheap k-way merge."""
        np = self._np
        merged = np.sort(np.concatenate([post[start[w]:start[w + 1]] for w in words]), kind="stable")
        if not len(merged):
            return merged, merged
        edges = np.flatnonzero(np.diff(merged)) + 1
        firsts = np.concatenate(([0], edges))
        counts = np.diff(np.concatenate((firsts, [len(merged)])))
        return merged[firsts], counts

    def _exact_best(self, ids, n, skip_unit) -> float:
        """Highest exact Jaccard between the query (in ``_qmask``) and the instructions ``ids``."""
        np = self._np
        if skip_unit >= 0:
            ids = ids[self._unit[ids] != skip_unit]
        if not len(ids):
            return 0.0
        lens = self._lengths[ids]
        ends = np.cumsum(lens)
        firsts = ends - lens
        offsets = np.repeat(self._indptr[ids] - firsts, lens) + np.arange(int(ends[-1]))
        hits = self._qmask[self._words[offsets]].astype(np.int64)
        inter = np.add.reduceat(hits, firsts)
        return float((inter / (n + lens - inter)).max())


def measure_split(s: int, name: str, tokens: list[tuple[int, ...]], split_of: list[int], k: int,
                  index: NeighbourIndex, *, seed: int, exact_limit: int = 5000, sample: int = 1000) -> OverlapValue:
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
    values = [index.nearest(tokens[i], s) for i in queries]
    nn = sum(values) / len(values) if values else 0.0
    se = 0.0
    if err and len(values) > 1:
        se = math.sqrt(sum((v - nn) ** 2 for v in values) / (len(values) - 1) / len(values))
    return OverlapValue(name, nn, err, se, len(queries), type_cov, token_cov, len(members))


@dataclass
class RepairResult:
    split: str
    measure: str
    ceiling: float
    before: float
    after: float
    swaps: int
    met: bool
    final: OverlapValue | None = None

    @property
    def missed_by(self) -> float:
        return max(0.0, self.after - self.ceiling)

    def as_dict(self) -> dict:
        return {"split": self.split, "measure": self.measure, "ceiling": self.ceiling,
                "before": round(self.before, 6), "after": round(self.after, 6), "swaps": self.swaps,
                "met": self.met, "missed_by": round(self.missed_by, 6)}


def lower_overlap(placement, split_of: list[int], tokens: list[tuple[int, ...]], index: NeighbourIndex,
                  s: int, name: str, measure: str, ceiling: float, *, seed: int, pool: int = 1500,
                  rounds: int = 12, exact_limit: int = 5000, sample: int = 1000) -> RepairResult:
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
        nonlocal last
        last = measure_split(s, name, tokens, split_of, k, index, seed=seed, exact_limit=exact_limit,
                             sample=sample)
        return last.value(measure)

    last: OverlapValue | None = None
    before = value = current()
    swaps = 0
    if value <= ceiling:
        return RepairResult(name, measure, ceiling, before, value, 0, True, last)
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
            _swap(placement, split_of, members, index, u, v)
        new = current()
        if new < value:
            value, swaps = new, swaps + len(chosen)
            if value <= ceiling:
                break
            batch = None
        else:
            for _, u, v in reversed(chosen):
                _swap(placement, split_of, members, index, u, v)
            batch //= 2
            if batch == 0:
                break
    return RepairResult(name, measure, ceiling, before, value, swaps, value <= ceiling)  # final left unset


def _swap(placement, split_of: list[int], members: dict[int, list[int]], index: NeighbourIndex,
          u: int, v: int) -> None:
    ju, jv = placement.split_of[u], placement.split_of[v]
    placement.place(u, jv)
    placement.place(v, ju)
    for i in members[u]:
        split_of[i] = jv
    for i in members[v]:
        split_of[i] = ju
    index.moved(members[u], jv)
    index.moved(members[v], ju)


def _pairs(placement, inside, outside, members, split_of, tokens, index, s, measure):
    """(estimated gain, unit in s, unit elsewhere) for swappable pairs, best first."""
    units = placement.units
    by_sig: dict[tuple, list[list[int]]] = {}
    for u in inside:
        by_sig.setdefault(units.signature(u), [[], []])[0].append(u)
    for v in outside:
        by_sig.setdefault(units.signature(v), [[], []])[1].append(v)
    by_sig = {sig: sides for sig, sides in by_sig.items() if sides[0] and sides[1]}
    # only units with a possible partner are worth scoring
    inside = [u for sides in by_sig.values() for u in sides[0]]
    outside = [v for sides in by_sig.values() for v in sides[1]]
    if measure == "nn-jaccard":
        # a unit of s contributes its instructions' nearest-neighbour similarity; a unit from elsewhere would
        # contribute about its similarity to the rest without itself
        out_score = {u: sum(index.nearest(tokens[i], s) for i in members[u]) for u in inside}
        in_score = {v: sum(index.nearest(tokens[i], s, v) for i in members[v]) for v in outside}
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
    pairs = []
    for ins, outs in by_sig.values():
        ins.sort(key=lambda u: (-out_score[u], u))
        outs.sort(key=lambda v: (in_score[v], v))
        for u, v in zip(ins, outs):
            gain = out_score[u] - in_score[v]
            if gain <= 0:
                break
            pairs.append((gain, u, v))
    pairs.sort(key=lambda p: (-p[0], p[1], p[2]))
    return pairs

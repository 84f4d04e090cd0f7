"""``tage agree``: agreement between annotators' copies of one queue, over the instructions they share.

Instructions are matched by id. An instruction is compared between two corpora when both have it, both have
worked on it (status other than ``todo``; ``all_statuses`` compares every shared one) and both have the same
tokens (an instruction whose text differs between copies is listed under ``token_mismatches`` and left out:
its spans cannot be compared). The report is one JSON-ready dict; :mod:`.report` prints and draws it.
"""

from __future__ import annotations

import contextlib
import gc
import heapq
import json
from array import array
from collections import Counter, defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import combinations
from pathlib import Path

import numpy as np

from ..codecs.spanstring import write_span_string
from ..corpus import Record
from ..errors import TageError
from ..inventory import DEFAULT_VOCABULARY, find_vocabulary
from ..model import GroundingLayer, Task
from .corpora import corpus_names, index_corpus, is_annotated
from .elements import ARGUMENTS_VIEW, GROUNDING_VIEW, TASKS_VIEW, TIERS, Item, render_item, tier_items, token_labels
from .measures import Codebook, Counts, cohen_kappa, compare_items, nominal_alpha

FORMAT = "tage-agreement/1"
#: what a disagreement is ranked by, most serious first (a missed task outweighs any number of modifiers)
RANK = (*TIERS, "grounding_tokens")


@dataclass(slots=True)
class Version:
    """One annotator's version of one instruction, reduced to what the measures read."""

    file: Path
    line: int
    status: str
    annotated: bool
    tokens: tuple[str, ...]
    tasks: tuple[Task, ...]
    grounding: tuple[GroundingLayer, ...]
    items: tuple[tuple[Item, ...], ...]  # per tier, in TIERS order
    labels: dict[str, tuple[int, ...]]  # token-label view -> label codes


@dataclass
class _Pair:
    a: int
    b: int
    shared: int = 0
    compared: int = 0
    tiers: dict[str, Counts] = field(default_factory=lambda: {t: Counts() for t in TIERS})
    per_task_type: dict[str, Counts] = field(default_factory=dict)
    per_argument_type: dict[str, Counts] = field(default_factory=dict)
    codes: dict[str, tuple[array, array]] = field(
        default_factory=lambda: {v: (array("q"), array("q")) for v in (TASKS_VIEW, ARGUMENTS_VIEW)})
    tokens: int = 0

    def add_labels(self, va: Version, vb: Version) -> None:
        n = len(va.tokens)
        for view in va.labels.keys() | vb.labels.keys():
            if view not in self.codes:  # a layer first seen here: the tokens before it were all O
                self.codes[view] = (array("q", bytes(8 * self.tokens)), array("q", bytes(8 * self.tokens)))
        zeros = None
        for view, (ca, cb) in self.codes.items():
            x, y = va.labels.get(view), vb.labels.get(view)
            if x is None or y is None:
                zeros = zeros or (0,) * n
            ca.extend(zeros if x is None else x)
            cb.extend(zeros if y is None else y)
        self.tokens += n


@contextlib.contextmanager
def _collector_paused():
    """Hundreds of thousands of small tuples stay alive from the reading to the report; the cyclic garbage
    collector would walk them all again and again (it doubled the time on the ALFRED queue) and finds no cycles."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _tasks_text(tasks: Sequence[Task]) -> str:
    try:
        return write_span_string(tuple(tasks))
    except ValueError:  # a type the span notation cannot spell: show it as JSON rather than not at all
        return json.dumps([{"span": [t.span.start, t.span.end], "type": t.type,
                            "arguments": [[a.span.start, a.span.end, a.type] for a in t.arguments]} for t in tasks],
                          ensure_ascii=False)


def agreement_report(paths: Sequence[Path | str], names: Sequence[str] = (), vocabulary: str = DEFAULT_VOCABULARY,
                     all_statuses: bool = False, top: int = 50) -> dict:
    """Every figure of ``tage agree`` for the corpora at ``paths`` (two or more), as a dict (see docs/agreement.md).

    ``vocabulary`` grounds the arguments of the grounded tier; ``top`` disagreements are listed (0: all)."""
    with _collector_paused():
        return _report(paths, names, vocabulary, all_statuses, top)


def _report(paths, names, vocabulary: str, all_statuses: bool, top: int) -> dict:
    paths = [Path(p) for p in paths]
    if len(paths) < 2:
        raise TageError("agreement needs at least two corpora", fix="tage agree ana/ ben/ [chi/ ...]")
    names = corpus_names(paths, names)
    vocab = find_vocabulary(vocabulary)
    unknown = vocab.unknown if vocab else "unk"
    books: defaultdict[str, Codebook] = defaultdict(Codebook)

    def version(rec: Record, first: dict[str, Version] | None) -> Version:
        ins = rec.instruction
        same = first.get(ins.id) if first is not None else None
        if same is not None and same.tokens == ins.tokens and same.tasks == ins.tasks and same.grounding == ins.grounding:
            # the usual case where annotators agree: the first corpus's items and labels serve again (and pairs
            # compare them by identity); comparing the layers costs a fraction of computing them
            return Version(rec.file, rec.line, ins.status.value, is_annotated(ins), same.tokens, same.tasks,
                           same.grounding, same.items, same.labels)
        labels = {view: books[view].encode(lab) for view, lab in token_labels(ins).items()}
        return Version(rec.file, rec.line, ins.status.value, is_annotated(ins), ins.tokens, ins.tasks, ins.grounding,
                       tier_items(ins.tasks, ins.layer(vocabulary), unknown), labels)

    corpora: list[dict[str, Version]] = []
    for p in paths:
        first = corpora[0] if corpora else None
        corpora.append(index_corpus(p, lambda rec: version(rec, first)))
    usable = (lambda v: True) if all_statuses else (lambda v: v.annotated)

    order: dict[str, int] = {}
    for c in corpora:
        for ident in c:
            order.setdefault(ident, len(order))
    mismatched: set[str] = set()
    for ident in order:
        present = [c[ident] for c in corpora if ident in c and usable(c[ident])]
        if len(present) >= 2 and any(v.tokens != present[0].tokens for v in present[1:]):
            mismatched.add(ident)

    disagreement: dict[str, list[int]] = {}
    pairs = [_compare_pair(i, j, corpora, order, usable, mismatched, disagreement)
             for i, j in combinations(range(len(corpora)), 2)]

    pair_dicts = [_pair_dict(p, names) for p in pairs]
    return {
        "format": FORMAT,
        "vocabulary": vocab.key if vocab else vocabulary,
        "compared": "every shared instruction" if all_statuses else "shared instructions every copy has worked on (not todo)",
        "corpora": [{"name": n, "path": str(p), "instructions": len(c), "annotated": sum(v.annotated for v in c.values())}
                    for n, p, c in zip(names, paths, corpora)],
        "pairs": pair_dicts,
        "overall": _overall(pairs, pair_dicts, corpora, order, usable, mismatched),
        "matrix": _matrix(pairs, names),
        "disagreements": _disagreements(disagreement, corpora, names, order, usable, top),
        "token_mismatches": [_mismatch(ident, corpora, names) for ident in sorted(mismatched, key=order.__getitem__)],
    }


def _compare_pair(i: int, j: int, corpora: list[dict[str, Version]], order: dict[str, int], usable,
                  mismatched: set[str], disagreement: dict[str, list[int]]) -> _Pair:
    """Count one pair's tiers and token labels; add each instruction's unmatched items to ``disagreement``."""
    pair = _Pair(i, j)
    a, b = corpora[i], corpora[j]
    if len(b) < len(a):
        shared = sorted((ident for ident in b if ident in a), key=order.__getitem__)
    else:
        shared = [ident for ident in a if ident in b]
    pair.shared = len(shared)
    for ident in shared:
        va, vb = a[ident], b[ident]
        if not (usable(va) and usable(vb)) or ident in mismatched:
            continue
        pair.compared += 1
        worse = [compare_items(tier, va.items[k], vb.items[k], pair.tiers[tier],
                               pair.per_task_type if tier == "task" else pair.per_argument_type if tier == "argument" else None)
                 for k, tier in enumerate(TIERS)]
        worse.append(_grounding_differences(va, vb))
        if any(worse):
            acc = disagreement.setdefault(ident, [0] * len(RANK))
            for k, x in enumerate(worse):
                acc[k] += x
        pair.add_labels(va, vb)
    return pair


def _grounding_differences(va: Version, vb: Version) -> int:
    """Tokens whose grounding class differs, summed over the grounding layers (a missing layer is all O)."""
    if va.labels is vb.labels:
        return 0
    n, out = len(va.tokens), 0
    for view in va.labels.keys() | vb.labels.keys():
        if view.startswith(GROUNDING_VIEW):
            x, y = va.labels.get(view, (0,) * n), vb.labels.get(view, (0,) * n)
            out += sum(p != q for p, q in zip(x, y))
    return out


def _rounded(x: float | None) -> float | None:
    return None if x is None else round(x, 4)


def _pair_dict(p: _Pair, names: list[str]) -> dict:
    alpha, kappa = {}, {}
    for view, (ca, cb) in sorted(p.codes.items()):
        a, b = np.frombuffer(ca, dtype=np.int64), np.frombuffer(cb, dtype=np.int64)
        alpha[view] = _rounded(nominal_alpha(np.stack([a, b])))
        kappa[view] = _rounded(cohen_kappa(a, b))
    return {"a": names[p.a], "b": names[p.b], "shared": p.shared, "compared": p.compared, "tokens": p.tokens,
            "tiers": {t: c.as_dict() for t, c in p.tiers.items()}, "alpha": alpha, "kappa": kappa,
            "per_task_type": {k: c.as_dict() for k, c in sorted(p.per_task_type.items())},
            "per_argument_type": {k: c.as_dict() for k, c in sorted(p.per_argument_type.items())}}


def _summed(pairs: list[_Pair], attr: str) -> dict[str, Counts]:
    out: dict[str, Counts] = {}
    for p in pairs:
        for k, c in getattr(p, attr).items():
            out.setdefault(k, Counts()).add(c)
    return out


def _overall(pairs: list[_Pair], pair_dicts: list[dict], corpora: list[dict[str, Version]], order: dict[str, int],
             usable, mismatched) -> dict:
    """Every pair's counts summed (micro-averaged over pairs); alpha over all coders at once, each unit a token
    of an instruction at least two corpora have worked on."""
    views = sorted({v for p in pairs for v in p.codes})
    if len(corpora) == 2:
        alpha = pair_dicts[0]["alpha"]  # the same units and coders as the one pair
    else:
        rows: dict[str, list[array]] = {v: [array("q") for _ in corpora] for v in views}
        for ident in order:
            present = [c.get(ident) for c in corpora]
            present = [v if v is not None and usable(v) else None for v in present]
            if sum(v is not None for v in present) < 2 or ident in mismatched:
                continue
            n = len(next(v for v in present if v is not None).tokens)
            for view in views:
                for k, v in enumerate(present):
                    rows[view][k].extend((-1,) * n if v is None else v.labels.get(view, (0,) * n))
        alpha = {view: _rounded(nominal_alpha(np.stack([np.frombuffer(r, dtype=np.int64) for r in rows[view]])))
                 for view in views}
    compared = sum(1 for ident in order if ident not in mismatched
                   and sum(1 for c in corpora if ident in c and usable(c[ident])) >= 2)
    return {"compared": compared, "pairs": len(pairs),
            "tiers": {t: c.as_dict() for t, c in _summed(pairs, "tiers").items()}, "alpha": alpha,
            "per_task_type": {k: c.as_dict() for k, c in sorted(_summed(pairs, "per_task_type").items())},
            "per_argument_type": {k: c.as_dict() for k, c in sorted(_summed(pairs, "per_argument_type").items())}}


def _matrix(pairs: list[_Pair], names: list[str]) -> dict:
    """names x names F1 per tier, exact and relaxed; the diagonal is an annotator with themself (1.0)."""
    n = len(names)
    out: dict = {"names": names, "f1": {}}
    for tier in TIERS:
        for mode in ("exact", "relaxed"):
            m: list[list[float | None]] = [[1.0 if i == j else None for j in range(n)] for i in range(n)]
            for p in pairs:
                c = p.tiers[tier]
                m[p.a][p.b] = m[p.b][p.a] = _rounded(c.f1_exact if mode == "exact" else c.f1_relaxed)
            out["f1"].setdefault(tier, {})[mode] = m
    return out


def _only(versions: list[tuple[str, Version]], tier_index: int) -> dict[str, Counter]:
    """Per version, the items of one tier that at least one other version lacks."""
    counts = [(name, Counter(v.items[tier_index])) for name, v in versions]
    out = {}
    for name, c in counts:
        missing = Counter()
        for other, d in counts:
            if other != name:
                missing |= c - d
        out[name] = missing
    return out


def _parent(tier: str, item: Item) -> tuple[str, Item] | None:
    """The item one tier up that ``item`` belongs to: an argument's task, a grounding's or modifier's argument."""
    labels, spans = item
    if tier == "argument":
        return "task", (labels[:1], spans[:1])
    if tier in ("grounded", "modifier"):
        return "argument", (labels[:2], spans[:2])
    return None


def _topmost(only: dict[str, dict[str, Counter]], name: str) -> list[tuple[str, Item]]:
    """The items only some versions have, without those whose parent is itself such an item (a task typed
    differently would otherwise list every argument, grounding and modifier under it again)."""
    out = []
    for tier in TIERS:
        for item in sorted(only[tier][name].elements()):
            parent = _parent(tier, item)
            if parent is None or not only[parent[0]][name][parent[1]]:
                out.append((tier, item))
    return out


def _disagreements(scores: dict[str, list[int]], corpora, names, order, usable, top: int) -> dict:
    def key(ident: str) -> tuple:
        return (*(-x for x in scores[ident]), order[ident])

    ranked = sorted(scores, key=key) if top <= 0 else heapq.nsmallest(top, scores, key=key)
    shown = []
    for ident in ranked:
        versions = [(n, c[ident]) for n, c in zip(names, corpora) if ident in c and usable(c[ident])]
        tokens = versions[0][1].tokens
        only = {tier: _only(versions, k) for k, tier in enumerate(TIERS)}
        shown.append({
            "id": ident, "text": " ".join(tokens), "differences": dict(zip(RANK, scores[ident])),
            "versions": [{"name": n, "file": str(v.file), "line": v.line, "status": v.status,
                          "tasks": _tasks_text(v.tasks),
                          "grounding": {g.vocabulary: " ".join(g.tags) for g in v.grounding},
                          "only_here": [{"tier": tier, "item": render_item(tier, item, tokens)}
                                        for tier, item in _topmost(only, n)]}
                         for n, v in versions]})
    return {"instructions": len(scores), "shown": shown}


def _mismatch(ident: str, corpora, names) -> dict:
    return {"id": ident, "versions": [{"name": n, "file": str(c[ident].file), "line": c[ident].line,
                                       "text": " ".join(c[ident].tokens)} for n, c in zip(names, corpora) if ident in c]}

"""Scores of predicted instructions against gold — the paper's strict F1 and a stricter span-exact score.

Pure Python (no torch), so ``tage evaluate --pred`` works with the core alone.

**Strict F1** (the paper's table, as the release's scorer defines it), over the seq2seq view
(:class:`~tage_data.codecs.seq2seq.Seq2SeqTask`): lowercased types, phrases and groundings, each argument with
its grounding (``unk`` counts as a label). A predicted task *matches* a gold task when type and phrase are
equal; only arguments are counted: an argument is a hit when it sits in a matched task and its (type, phrase)
— or (type, phrase, grounding) "with grounding" — equals an argument of that gold task. Precision = hits /
predicted arguments, recall = hits / gold arguments. What the release's scorer gets wrong, and what we do
instead:

* a gold argument can be hit repeatedly      -> each gold argument (and gold task) is matched at most once;
* greedy task matching depends on order      -> among tasks with equal (type, phrase), the assignment
                                                 with the most argument hits is chosen;
* unknown types / malformed pieces ignored   -> they are predictions: false positives;
* one stray leading ``;`` zeroes a row       -> empty pieces carry nothing and are skipped, the rest scores;
* fewer predictions than gold rows accepted  -> a prediction list of the wrong length is an error;
* per-type precision and recall swapped      -> precision = hits / predicted, recall = hits / gold.

**Span-exact** (ours): tasks count as well as arguments; a task is (span, type), an argument is
(its task's span and type, span, type [, grounding]); each gold item matched at most once.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

from .codecs.seq2seq import Seq2SeqArgument, Seq2SeqTask, scan_seq2seq
from .inventory import DEFAULT_VOCABULARY
from .model import Instruction
from .exports.release import instruction_to_seq2seq

NONE = "None"  # the confusion matrix's row / column for a missed or spurious task


class Spans(NamedTuple):
    """Where a task and its arguments are in the tokens (0-based, inclusive), in the task's argument order."""

    task: tuple[int, int]
    arguments: tuple[tuple[int, int], ...]


@dataclass(frozen=True)
class Row:
    """One instruction as the scorer sees it: its seq2seq view, case-folded. ``unreadable``: tasks and arguments
    of a prediction that could not be read (false positives); ``spans``: one per task, None when the source
    has none (a seq2seq string)."""

    id: str
    tasks: tuple[Seq2SeqTask, ...]
    unreadable: int = 0
    spans: tuple[Spans, ...] | None = None

    def __post_init__(self) -> None:
        if self.spans is not None and (len(self.spans) != len(self.tasks) or any(
                len(s.arguments) != len(t.arguments) for s, t in zip(self.spans, self.tasks))):
            raise ValueError(f"row {self.id}: spans do not line up with the tasks")

    @property
    def has_spans(self) -> bool:
        return self.spans is not None


def _folded(tasks: Iterable[Seq2SeqTask]) -> tuple[Seq2SeqTask, ...]:
    """The comparison is case-blind (the notation is lowercase; gold and a model may not be)."""
    return tuple(Seq2SeqTask(t.type.lower(), t.phrase.lower(), tuple(
        Seq2SeqArgument(a.type.lower(), a.phrase.lower(), a.grounding.lower()) for a in t.arguments)) for t in tasks)


def row_from_instruction(ins: Instruction, vocabulary: str = DEFAULT_VOCABULARY, unknown: str = "unk") -> Row:
    spans = tuple(Spans((t.span.start, t.span.end), tuple((a.span.start, a.span.end) for a in t.arguments))
                  for t in ins.tasks)
    return Row(ins.id, _folded(instruction_to_seq2seq(ins, vocabulary, unknown)), spans=spans)


def row_from_seq2seq(text: str, id: str) -> Row:
    """A prediction in the release's seq2seq notation, read tolerantly (:func:`scan_seq2seq`): every task or
    argument that cannot be read is counted (``unreadable``) instead of dropped."""
    scan = scan_seq2seq(text)
    return Row(id, _folded(scan.tasks), scan.unreadable)


# -- counting ---------------------------------------------------------------------------------------------
@dataclass
class PRF:
    tp: int = 0
    pred: int = 0
    gold: int = 0

    @property
    def precision(self) -> float:
        return self.tp / self.pred if self.pred else 0.0

    @property
    def recall(self) -> float:
        return self.tp / self.gold if self.gold else 0.0

    @property
    def f1(self) -> float:
        p, r = self.precision, self.recall
        return 2 * p * r / (p + r) if p + r else 0.0

    def add(self, other: "PRF") -> None:
        self.tp += other.tp
        self.pred += other.pred
        self.gold += other.gold

    def as_dict(self) -> dict:
        return {"precision": round(self.precision, 4), "recall": round(self.recall, 4), "f1": round(self.f1, 4),
                "tp": self.tp, "pred": self.pred, "gold": self.gold}


def _arg_key(a: Seq2SeqArgument, grounded: bool) -> tuple:
    return (a.type, a.phrase, a.grounding) if grounded else (a.type, a.phrase)


def _hits(gold: Seq2SeqTask, pred: Seq2SeqTask, grounded: bool, known_args: frozenset[str] | None) -> Counter:
    """Argument hits between two matched tasks: a multiset intersection (each gold argument once)."""
    g = Counter(_arg_key(a, grounded) for a in gold.arguments)
    p = Counter(_arg_key(a, grounded) for a in pred.arguments if known_args is None or a.type in known_args)
    return g & p


def match_tasks(gold: Sequence[Seq2SeqTask], pred: Sequence[Seq2SeqTask], grounded: bool,
                known_tasks: frozenset[str] | None = None, known_args: frozenset[str] | None = None) -> list[tuple[int, int]]:
    """Pairs (gold index, pred index) of equal (type, phrase), each index used once, maximising argument hits.

    Tasks sharing a (type, phrase) are few, so an exact search over the gold subsets is cheap; for more than
    10 such gold tasks in one instruction it falls back to greedy matching by hits."""
    groups: dict[tuple, tuple[list[int], list[int]]] = {}
    for i, t in enumerate(gold):
        groups.setdefault((t.type, t.phrase), ([], []))[0].append(i)
    for i, t in enumerate(pred):
        if (t.type, t.phrase) in groups and (known_tasks is None or t.type in known_tasks):
            groups[(t.type, t.phrase)][1].append(i)
    pairs: list[tuple[int, int]] = []
    for gi, pi in groups.values():
        if not pi:
            continue
        w = [[sum(_hits(gold[g], pred[p], grounded, known_args).values()) for g in gi] for p in pi]
        pairs += _best_assignment(gi, pi, w)
    return sorted(pairs)


def _best_assignment(gi: list[int], pi: list[int], w: list[list[int]]) -> list[tuple[int, int]]:
    if len(gi) > 10:
        used, out = set(), []
        for p in sorted(range(len(pi)), key=lambda p: -max(w[p])):
            free = [g for g in range(len(gi)) if g not in used]
            if free:
                g = max(free, key=lambda g: w[p][g])
                used.add(g)
                out.append((gi[g], pi[p]))
        return out
    # DP over predictions, state = set of gold tasks already taken (bitmask); value = (hits, pairs, choices).
    best: dict[int, tuple[int, int, tuple]] = {0: (0, 0, ())}
    for p in range(len(pi)):
        nxt = dict(best)
        for mask, (score, npairs, chosen) in best.items():
            for g in range(len(gi)):
                if not mask & (1 << g):
                    cand = (score + w[p][g], npairs + 1, chosen + ((gi[g], pi[p]),))
                    key = mask | (1 << g)
                    if key not in nxt or cand[:2] > nxt[key][:2]:
                        nxt[key] = cand
        best = nxt
    return list(max(best.values(), key=lambda v: v[:2])[2])


@dataclass
class Scores:
    """Counts of one scoring run; :meth:`as_dict` gives the JSON report."""

    instructions: int = 0
    strict: PRF = field(default_factory=PRF)
    strict_grounded: PRF = field(default_factory=PRF)
    per_task_type: dict[str, list[PRF]] = field(default_factory=dict)  # [without, with grounding]
    per_argument_type: dict[str, list[PRF]] = field(default_factory=dict)
    span_tasks: PRF = field(default_factory=PRF)
    span_all: PRF = field(default_factory=PRF)  # tasks + arguments
    span_all_grounded: PRF = field(default_factory=PRF)
    span_available: bool = True
    confusion: Counter = field(default_factory=Counter)  # (gold type, pred type) -> count
    # The arguments hit without grounding, by grounding: (phrase, gold grounding, predicted grounding) -> count.
    grounding: Counter = field(default_factory=Counter)

    def as_dict(self) -> dict:
        out = {"instructions": self.instructions,
               "precision": round(self.strict.precision, 4), "recall": round(self.strict.recall, 4),
               "f1": round(self.strict.f1, 4),
               "precision_grounded": round(self.strict_grounded.precision, 4),
               "recall_grounded": round(self.strict_grounded.recall, 4), "f1_grounded": round(self.strict_grounded.f1, 4),
               "strict": self.strict.as_dict(), "strict_grounded": self.strict_grounded.as_dict(),
               "per_task_type": {k: {"without_grounding": v[0].as_dict(), "with_grounding": v[1].as_dict()}
                                 for k, v in sorted(self.per_task_type.items())},
               "per_argument_type": {k: {"without_grounding": v[0].as_dict(), "with_grounding": v[1].as_dict()}
                                     for k, v in sorted(self.per_argument_type.items())}}
        if self.span_available:
            out["span_exact"] = {"tasks": self.span_tasks.as_dict(), "tasks_and_arguments": self.span_all.as_dict(),
                                 "tasks_and_arguments_grounded": self.span_all_grounded.as_dict()}
        out["confusion"] = [{"gold": g, "pred": p, "count": n} for (g, p), n in sorted(self.confusion.items())]
        out["grounding"] = self.grounding_summary()
        return out

    def grounding_summary(self, top: int = 20) -> dict:
        """Where the grounded F1 loses to the plain one: of the arguments hit without grounding, how many have
        the gold grounding, how many have ``unk`` where gold names a class (missed), a class where gold says
        ``unk`` (spurious), or another class; and the most frequent (gold, predicted) pairs among the errors."""
        kinds = Counter()
        pairs = Counter()
        for (_, g, p), n in self.grounding.items():
            kinds[grounding_error(g, p)] += n
            if g != p:
                pairs[(g, p)] += n
        return {"hit_without_grounding": sum(kinds.values()), **{k: kinds[k] for k in GROUNDING_KINDS},
                "most_frequent_errors": [{"gold": g, "pred": p, "count": n} for (g, p), n in
                                         sorted(pairs.items(), key=lambda x: (-x[1], x[0]))[:top]]}


GROUNDING_KINDS = ("right", "missed", "spurious", "wrong_class")


def grounding_error(gold: str, pred: str, unknown: str = "unk") -> str:
    """What kind of grounding a hit argument has: one of :data:`GROUNDING_KINDS`."""
    if gold == pred:
        return "right"
    if pred == unknown:
        return "missed"
    return "spurious" if gold == unknown else "wrong_class"


def _compare_grounding(gold: Seq2SeqTask, pred: Seq2SeqTask, out: Counter, known_args: frozenset[str] | None) -> None:
    """Pair the arguments of two matched tasks by (type, phrase), equal groundings first, and count each pair's
    (phrase, gold grounding, predicted grounding): the same pairs as the hits without grounding."""
    golds: dict[tuple, Counter] = {}
    preds: dict[tuple, Counter] = {}
    for a in gold.arguments:
        golds.setdefault(_arg_key(a, False), Counter())[a.grounding] += 1
    for a in pred.arguments:
        if known_args is None or a.type in known_args:
            preds.setdefault(_arg_key(a, False), Counter())[a.grounding] += 1
    for key, p in preds.items():
        g = golds.get(key)
        if not g:
            continue
        same = g & p
        for name, n in same.items():
            out[(key[1], name, name)] += n
        for gg, pg in zip(sorted((g - same).elements()), sorted((p - same).elements())):
            out[(key[1], gg, pg)] += 1


def _per(table: dict[str, list[PRF]], key: str, grounded: bool) -> PRF:
    return table.setdefault(key, [PRF(), PRF()])[int(grounded)]


def score_row(gold: Row, pred: Row, scores: Scores, known_tasks: frozenset[str] | None = None,
              known_args: frozenset[str] | None = None) -> None:
    scores.instructions += 1
    for grounded, total in ((False, scores.strict), (True, scores.strict_grounded)):
        row = PRF(pred=sum(len(t.arguments) for t in pred.tasks) + pred.unreadable,
                  gold=sum(len(t.arguments) for t in gold.tasks))
        for t in gold.tasks:
            _per(scores.per_task_type, t.type, grounded).gold += len(t.arguments)
            for a in t.arguments:
                _per(scores.per_argument_type, a.type, grounded).gold += 1
        for t in pred.tasks:
            _per(scores.per_task_type, t.type, grounded).pred += len(t.arguments)
            for a in t.arguments:
                _per(scores.per_argument_type, a.type, grounded).pred += 1
        for g, p in match_tasks(gold.tasks, pred.tasks, grounded, known_tasks, known_args):
            if not grounded:
                _compare_grounding(gold.tasks[g], pred.tasks[p], scores.grounding, known_args)
            hits = _hits(gold.tasks[g], pred.tasks[p], grounded, known_args)
            row.tp += sum(hits.values())
            _per(scores.per_task_type, gold.tasks[g].type, grounded).tp += sum(hits.values())
            for key, n in hits.items():
                _per(scores.per_argument_type, key[0], grounded).tp += n
        total.add(row)
    if gold.has_spans and pred.has_spans:
        _score_spans(gold, pred, scores, known_tasks, known_args)
    else:
        scores.span_available = False
    _confuse(gold, pred, scores)


def _span_items(row: Row, grounded: bool, known_tasks, known_args) -> tuple[Counter, Counter]:
    tasks, args = Counter(), Counter()
    for t, where in zip(row.tasks, row.spans):
        ok_task = known_tasks is None or t.type in known_tasks
        tasks[(where.task, t.type if ok_task else None)] += 1
        for a, span in zip(t.arguments, where.arguments):
            ok = ok_task and (known_args is None or a.type in known_args)
            key = (where.task, t.type, span, a.type) + ((a.grounding,) if grounded else ())
            args[key if ok else (None, len(args))] += 1  # an unknown type never matches: a key of its own
    return tasks, args


def _score_spans(gold: Row, pred: Row, scores: Scores, known_tasks, known_args) -> None:
    for grounded, total in ((False, scores.span_all), (True, scores.span_all_grounded)):
        gt, ga = _span_items(gold, grounded, None, None)
        pt, pa = _span_items(pred, grounded, known_tasks, known_args)
        task_hits, arg_hits = sum((gt & pt).values()), sum((ga & pa).values())
        total.add(PRF(task_hits + arg_hits, sum(pt.values()) + sum(pa.values()) + pred.unreadable,
                      sum(gt.values()) + sum(ga.values())))
        if not grounded:
            scores.span_tasks.add(PRF(task_hits, sum(pt.values()), sum(gt.values())))


def _confuse(gold: Row, pred: Row, scores: Scores) -> None:
    """Pair tasks by span (by phrase when a side has no spans); same type preferred; misses pair with None."""
    by_span = gold.has_spans and pred.has_spans

    def where(row: Row, i: int):
        return row.spans[i].task if by_span else row.tasks[i].phrase

    free = list(range(len(pred.tasks)))
    for gi, g in enumerate(gold.tasks):
        cands = [p for p in free if where(pred, p) == where(gold, gi)]
        if cands:
            p = next((p for p in cands if pred.tasks[p].type == g.type), cands[0])
            free.remove(p)
            scores.confusion[(g.type, pred.tasks[p].type)] += 1
        else:
            scores.confusion[(g.type, NONE)] += 1
    for p in free:
        scores.confusion[(NONE, pred.tasks[p].type)] += 1


def score_rows(gold: Iterable[Row], pred: Iterable[Row], known_tasks: Iterable[str] | None = None,
               known_args: Iterable[str] | None = None) -> Scores:
    """Score aligned rows. ``known_*``: the valid type names; other predicted types never hit."""
    gold, pred = list(gold), list(pred)
    if len(gold) != len(pred):
        raise ValueError(f"{len(pred)} predictions for {len(gold)} gold instructions")
    kt = frozenset(t.lower() for t in known_tasks) if known_tasks is not None else None
    ka = frozenset(a.lower() for a in known_args) if known_args is not None else None
    scores = Scores()
    for g, p in zip(gold, pred):
        score_row(g, p, scores, kt, ka)
    return scores


def score_inventory_rows(gold: Iterable[Row], pred: Iterable[Row]) -> Scores:
    """:func:`score_rows` with the inventory's task and argument types as the known types."""
    from .inventory import load_inventory

    inv = load_inventory()
    return score_rows(gold, pred, inv.task_types, inv.argument_types)


def score_instructions(gold: Sequence[Instruction], pred: Sequence[Instruction],
                       vocabulary: str = DEFAULT_VOCABULARY) -> Scores:
    """Score aligned instruction lists with the inventory's types as the known types."""
    return score_inventory_rows([row_from_instruction(i, vocabulary) for i in gold],
                                [row_from_instruction(i, vocabulary) for i in pred])

"""The strict F1 (the paper's definition, the release scorer's defects fixed) and the span-exact score."""

from __future__ import annotations

from dataclasses import dataclass

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tage_data.codecs.seq2seq import Seq2SeqArgument, Seq2SeqTask
from tage_data.scoring import NONE, Row, Spans, match_tasks, row_from_seq2seq, score_rows

TASKS = ["placing", "picking", "motion"]
ARGS = ["theme", "goal", "source"]


@dataclass(frozen=True)
class T:
    """A test task: its seq2seq view and where it is (spans default to (0, 0))."""

    task: Seq2SeqTask
    spans: Spans

    @property
    def arguments(self):
        return self.task.arguments


def task(type_, phrase, *args, span=(0, 0)):
    """args: (type, phrase, grounding[, span])."""
    return T(Seq2SeqTask(type_, phrase, tuple(Seq2SeqArgument(*a[:3]) for a in args)),
             Spans(span, tuple(a[3] if len(a) == 4 else (0, 0) for a in args)))


def row(tasks: list[T], unreadable: int = 0, spans: bool = True) -> Row:
    return Row("r", tuple(t.task for t in tasks), unreadable, tuple(t.spans for t in tasks) if spans else None)


def one(gold: list[T], pred: list[T], unreadable: int = 0, spans: bool = True):
    return score_rows([row(gold, spans=spans)], [row(pred, unreadable, spans)], TASKS, ARGS)


G = [task("placing", "put", ("theme", "book", "book"), ("goal", "table", "table"))]


def test_perfect_prediction_scores_one():
    s = one(G, G).as_dict()
    assert s["f1"] == s["f1_grounded"] == 1.0


def test_grounding_only_matters_with_grounding():
    pred = [task("placing", "put", ("theme", "book", "unk"), ("goal", "table", "table"))]
    s = one(G, pred).as_dict()
    assert s["f1"] == 1.0 and s["recall_grounded"] == 0.5 and s["precision_grounded"] == 0.5


def test_only_arguments_count_and_only_inside_a_matched_task():
    # Right arguments under a task of the wrong type, or the wrong phrase: no hit at all.
    for wrong in (task("picking", "put", *[(a.type, a.phrase, a.grounding) for a in G[0].arguments]),
                  task("placing", "place", *[(a.type, a.phrase, a.grounding) for a in G[0].arguments])):
        s = one(G, [wrong]).as_dict()
        assert s["strict"]["tp"] == 0 and s["strict"]["pred"] == 2 and s["strict"]["gold"] == 2
    # A task with no arguments counts nothing either way (tasks are not scored by the strict F1).
    s = one([task("motion", "go")], [task("motion", "go")]).as_dict()
    assert s["strict"] == {"precision": 0.0, "recall": 0.0, "f1": 0.0, "tp": 0, "pred": 0, "gold": 0}


def test_a_gold_argument_is_matched_at_most_once():
    """Release defect: repeating a correct argument hit the same gold again (F1 above 1 was possible)."""
    pred = [task("placing", "put", ("theme", "book", "book"), ("theme", "book", "book"), ("theme", "book", "book"))]
    s = one(G, pred).as_dict()
    assert s["strict"]["tp"] == 1 and s["precision"] == round(1 / 3, 4) and s["recall"] == 0.5
    # ... and a gold task is matched by one predicted task only.
    s = one(G, [G[0], G[0]]).as_dict()
    assert s["strict"]["tp"] == 2 and s["strict"]["pred"] == 4 and s["f1"] < 1


def test_task_matching_does_not_depend_on_order():
    """Release defect: the first unused gold task of equal type and phrase was taken, whatever its arguments."""
    gold = [task("picking", "take", ("theme", "cup", "cup")), task("picking", "take", ("theme", "plate", "plate"))]
    for pred in (gold, list(reversed(gold))):
        assert one(gold, pred).as_dict()["f1"] == 1.0
    pairs = match_tasks([t.task for t in gold], [t.task for t in reversed(gold)], grounded=False)
    assert sorted(pairs) == [(0, 1), (1, 0)]


def test_unknown_types_are_false_positives():
    """Release defect: predictions with types outside the inventory were silently ignored."""
    pred = [task("placing", "put", ("theme", "book", "book"), ("goal", "table", "table"), ("colour", "red", "unk"))]
    s = one(G, pred).as_dict()
    assert s["strict"]["pred"] == 3 and s["precision"] == round(2 / 3, 4) and s["recall"] == 1.0
    # An unknown task type never matches, even if gold (unvalidated) used the same spelling.
    odd = [task("dancing", "put", ("theme", "book", "book"))]
    assert one(odd, odd).as_dict()["strict"]["tp"] == 0


def test_malformed_pieces_are_false_positives():
    """Release defect: malformed pieces of a prediction string were silently dropped."""
    row = row_from_seq2seq("placing : put , theme : book :book , goal table :table , source : :unk", "r")
    assert [a.type for a in row.tasks[0].arguments] == ["theme"] and row.unreadable == 2
    s = score_rows([Row("r", (G[0].task,))], [row], TASKS, ARGS).as_dict()
    assert s["strict"]["pred"] == 3 and s["strict"]["tp"] == 1
    # A task head that cannot be read: the task and each of its arguments are false positives.
    bad = row_from_seq2seq("placing put , theme : book :book", "r")
    assert bad.tasks == () and bad.unreadable == 2


def test_a_stray_separator_does_not_zero_a_row():
    """Release defect: one leading ';' zeroed the whole row."""
    row = row_from_seq2seq(" ; placing : put , theme : book :book , goal : table :table", "r")
    assert row.unreadable == 0
    assert score_rows([Row("r", (G[0].task,))], [row], TASKS, ARGS).as_dict()["f1"] == 1.0


def test_wrong_number_of_predictions_is_an_error():
    """Release defect: fewer predictions than gold rows were silently accepted."""
    with pytest.raises(ValueError, match="1 predictions for 2 gold"):
        score_rows([row(G), row(G)], [row(G)])


def test_per_type_precision_and_recall_are_not_swapped():
    """Release defect: the per-type report swapped precision and recall."""
    gold = [task("placing", "put", ("theme", "book", "book"), ("theme", "pen", "pen"))]
    pred = [task("placing", "put", ("theme", "book", "book"), ("theme", "cup", "cup"), ("theme", "mug", "mug"))]
    theme = one(gold, pred).as_dict()["per_argument_type"]["theme"]["without_grounding"]
    assert theme["precision"] == round(1 / 3, 4) and theme["recall"] == 0.5
    placing = one(gold, pred).as_dict()["per_task_type"]["placing"]["without_grounding"]
    assert (placing["tp"], placing["pred"], placing["gold"]) == (1, 3, 2)


def test_span_exact_counts_tasks_and_needs_the_right_task():
    gold = [task("placing", "put", ("theme", "book", "book", (2, 2)), span=(0, 0))]
    same_phrase_other_span = [task("placing", "put", ("theme", "book", "book", (5, 5)), span=(0, 0))]
    s = one(gold, same_phrase_other_span).as_dict()
    assert s["f1"] == 1.0  # the strict F1 compares phrases ...
    assert s["span_exact"]["tasks"]["f1"] == 1.0
    assert s["span_exact"]["tasks_and_arguments"]["tp"] == 1  # ... the span-exact score spans: task only
    assert s["span_exact"]["tasks_and_arguments"]["gold"] == 2


def test_confusion_matrix_records_misses_as_none():
    gold = [task("placing", "put", span=(0, 0)), task("motion", "go", span=(3, 3))]
    pred = [task("picking", "put", span=(0, 0)), task("motion", "walk", span=(5, 5))]
    conf = {(c["gold"], c["pred"]): c["count"] for c in one(gold, pred).as_dict()["confusion"]}
    assert conf == {("placing", "picking"): 1, ("motion", NONE): 1, (NONE, "motion"): 1}


# -- properties ------------------------------------------------------------------------------------------
words = st.sampled_from(["cup", "red cup", "table", "the sink", "it"])
args = st.tuples(st.sampled_from(ARGS + ["oddtype"]), words, st.sampled_from(["cup", "table", "unk"]))
tasks = st.builds(lambda t, p, a: task(t, p, *a), st.sampled_from(TASKS), st.sampled_from(["put", "take", "go"]),
                  st.lists(args, max_size=4))
rows = st.lists(tasks, max_size=4)


@settings(max_examples=150, deadline=None)
@given(rows)
def test_gold_against_itself_is_perfect(gold):
    known = [t for t in gold if all(a.type in ARGS for a in t.arguments)]
    s = one(known, known).as_dict()
    n = sum(len(t.arguments) for t in known)
    assert s["strict"]["tp"] == n and (n == 0 or s["f1"] == 1.0)


@settings(max_examples=200, deadline=None)
@given(rows, rows)
def test_scores_are_bounded_and_hits_never_exceed_either_side(gold, pred):
    s = one(gold, pred, spans=False).as_dict()
    for key in ("strict", "strict_grounded"):
        x = s[key]
        assert x["tp"] <= min(x["pred"], x["gold"]) and 0.0 <= x["f1"] <= 1.0
    assert s["strict_grounded"]["tp"] <= s["strict"]["tp"]


@settings(max_examples=100, deadline=None)
@given(rows, rows)
def test_score_does_not_depend_on_prediction_order(gold, pred):
    a = one(gold, pred, spans=False).as_dict()
    b = one(gold, list(reversed(pred)), spans=False).as_dict()
    assert a["strict"] == b["strict"] and a["strict_grounded"] == b["strict_grounded"]


phrase = st.lists(st.sampled_from(["the", "red", "cup", "table", "it", "kitchen"]), min_size=1, max_size=3).map(" ".join)
s2s_tasks = st.lists(st.tuples(st.sampled_from(TASKS), phrase,
                               st.lists(st.tuples(st.sampled_from(ARGS), phrase, st.sampled_from(["cup", "unk"])),
                                        max_size=3)), min_size=1, max_size=3)


@settings(max_examples=150, deadline=None)
@given(s2s_tasks)
def test_tolerant_reader_reads_what_the_writer_writes(structure):
    from tage_data.codecs.seq2seq import Seq2SeqArgument, Seq2SeqTask, write_seq2seq

    text = write_seq2seq([Seq2SeqTask(t, p, tuple(Seq2SeqArgument(*a) for a in args)) for t, p, args in structure])
    row = row_from_seq2seq(text, "r")
    assert row.unreadable == 0
    assert [(t.type, t.phrase, [(a.type, a.phrase, a.grounding) for a in t.arguments]) for t in row.tasks] == \
        [(t, p, [tuple(a) for a in args]) for t, p, args in structure]


def test_case_does_not_matter():
    """The notation is lowercase, but a model (or a hand-written gold CSV) may not be: the comparison folds case."""
    pred = row_from_seq2seq("Placing : Put , Theme : Book :Book , goal : TABLE :table", "r")
    assert pred.unreadable == 0
    assert score_rows([row(G)], [pred], TASKS, ARGS).as_dict()["f1_grounded"] == 1.0


def test_spans_must_line_up_with_the_tasks():
    with pytest.raises(ValueError, match="spans do not line up"):
        Row("r", (G[0].task,), spans=(Spans((0, 0), ()),))


def test_grounding_breakdown_names_each_kind_of_grounding_error():
    gold = [task("placing", "put", ("theme", "book", "book"), ("goal", "table", "table"), ("theme", "pen", "unk"),
                 ("source", "shelf", "shelf"))]
    pred = [task("placing", "put", ("theme", "book", "book"), ("goal", "table", "unk"), ("theme", "pen", "cup"),
                 ("source", "shelf", "table"), ("goal", "floor", "unk"))]
    g = one(gold, pred).as_dict()["grounding"]
    assert (g["hit_without_grounding"], g["right"], g["missed"], g["spurious"], g["wrong_class"]) == (4, 1, 1, 1, 1)
    assert {(e["gold"], e["pred"]) for e in g["most_frequent_errors"]} == {("table", "unk"), ("unk", "cup"),
                                                                          ("shelf", "table")}


def test_grounding_breakdown_pairs_equal_groundings_first():
    # Two gold arguments with the same type and phrase: the prediction that agrees is paired with its twin,
    # whatever the order, so one is right and one is another class.
    gold = [task("placing", "put", ("theme", "cup", "cup"), ("theme", "cup", "mug"))]
    for pred_groundings in (("bowl", "mug"), ("mug", "bowl")):
        pred = [task("placing", "put", *[("theme", "cup", x) for x in pred_groundings])]
        g = one(gold, pred).as_dict()["grounding"]
        assert (g["right"], g["wrong_class"]) == (1, 1)


@settings(max_examples=150, deadline=None)
@given(rows, rows)
def test_grounding_breakdown_covers_the_hits_without_grounding(gold, pred):
    s = one(gold, pred, spans=False).as_dict()
    g = s["grounding"]
    assert g["hit_without_grounding"] == s["strict"]["tp"]
    assert g["right"] + g["missed"] + g["spurious"] + g["wrong_class"] == g["hit_without_grounding"]
    # "right" is the grounded hits of the task pairing made without grounding; the grounded score picks the
    # pairing with the most grounded hits, so it can only be higher.
    assert g["right"] <= s["strict_grounded"]["tp"]

"""Length-bucketed batches and name swaps (train.bucket, train.augment): what they change and what they keep."""

from __future__ import annotations

import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

torch = pytest.importorskip("torch")

from tage_model.augment import NameSwaps, chunks  # noqa: E402
from tage_model.data import Example, Labels  # noqa: E402
from tage_model.train import batch_order  # noqa: E402

LABELS = Labels.default("tage-release@1")
B = {name: LABELS.tags.index(f"B-{name}") for name in ("cup", "table", "chair", "sofa")}
I = {name: LABELS.tags.index(f"I-{name}") for name in B}


def test_buckets_hold_instructions_of_neighbouring_lengths_and_every_one_once():
    lengths = [random.Random(i).randint(1, 30) for i in range(103)]
    order = batch_order(lengths, 16, torch.Generator().manual_seed(5), bucket=True)
    assert sorted(order) == list(range(103))
    batches = [order[b: b + 16] for b in range(0, 103, 16)]
    assert len(batches[-1]) == 103 % 16  # the short batch comes last, so every rank / step reads whole batches
    spans = sorted((min(lengths[i] for i in b), max(lengths[i] for i in b)) for b in batches)
    for (lo, hi), (next_lo, _) in zip(spans, spans[1:]):
        assert hi <= next_lo  # the batches cut one length-sorted list
    plain = batch_order(lengths, 16, torch.Generator().manual_seed(5), bucket=False)
    padded_to = sum(max(lengths[i] for i in plain[b: b + 16]) for b in range(0, 103, 16))
    assert sum(hi for _, hi in spans) < padded_to  # fewer word steps for the recurrences
    again = batch_order(lengths, 16, torch.Generator().manual_seed(5), bucket=True)
    other_epoch = batch_order(lengths, 16, torch.Generator().manual_seed(6), bucket=True)
    assert again == order and other_epoch != order


def test_without_buckets_the_order_is_the_plain_permutation():
    lengths = list(range(40))
    assert batch_order(lengths, 8, torch.Generator().manual_seed(3), bucket=False) == \
        torch.randperm(40, generator=torch.Generator().manual_seed(3)).tolist()


def test_names_come_from_the_vocabulary_the_lexicons_that_map_onto_it_and_the_training_split():
    seen = Example(["sit", "on", "the", "grey", "couch"], [(0, 0, 1)], [[(3, 4, 1)]],
                   [0, 0, 0, B["sofa"], I["sofa"]])
    swaps = NameSwaps.build(LABELS, [seen])
    chair = swaps.names[B["chair"]]
    assert ("chair",) in chair  # the class name
    assert ("recliner",) in chair and ("easy", "chair") in chair  # alfred-objects ArmChair maps from chair
    assert ("grey", "couch") in swaps.names[B["sofa"]]  # as the training split grounds it


# An example: words w0..wn; some one- or two-word names of the four classes; tasks and arguments whose spans
# start and end on any word (so some cut a name, which must then stay).
@st.composite
def examples(draw):
    n = draw(st.integers(1, 14))
    tags = [0] * n
    i = 0
    while i < n:
        if draw(st.booleans()):
            name = draw(st.sampled_from(sorted(B)))
            width = min(draw(st.integers(1, 2)), n - i)
            tags[i: i + width] = [B[name]] + [I[name]] * (width - 1)
            i += width
        i += 1
    span = st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)).map(sorted)
    tasks = draw(st.lists(span, max_size=3))
    args = [draw(st.lists(span, max_size=3)) for _ in tasks]
    return Example([f"w{k}" for k in range(n)], [(s, e, 1) for s, e in tasks],
                   [[(s, e, 2) for s, e in a] for a in args], tags)


SWAPS = NameSwaps({B["cup"]: [("cup",), ("mug",), ("coffee", "mug")], B["table"]: [("table",), ("desk",)],
                   B["chair"]: [("chair",), ("easy", "chair")], B["sofa"]: [("sofa",), ("grey", "couch")]}, LABELS)


def _outside(ex: Example) -> list[tuple[str, int]]:
    """The words outside names, each with the number of names before it."""
    starts = {c.start: c for c in chunks(ex.tags, LABELS)}
    out, names, i = [], 0, 0
    while i < len(ex.tokens):
        if i in starts:
            names, i = names + 1, starts[i].end + 1
        else:
            out.append((ex.tokens[i], names))
            i += 1
    return out


@settings(max_examples=300, deadline=None)
@given(examples(), st.integers(0, 10_000))
def test_a_swap_changes_names_only_and_every_span_follows_its_words(ex, seed):
    new = SWAPS.swap(ex, random.Random(seed), 1.0)
    assert len(new.tokens) == len(new.tags)
    old_chunks, new_chunks = chunks(ex.tags, LABELS), chunks(new.tags, LABELS)
    assert [c.tag for c in old_chunks] == [c.tag for c in new_chunks]  # the same classes, in order
    assert _outside(new) == _outside(ex)  # every other word kept, between the same names
    for c_old, c_new in zip(old_chunks, new_chunks):
        words = tuple(new.tokens[c_new.start: c_new.end + 1])
        if words != tuple(ex.tokens[c_old.start: c_old.end + 1]):
            assert words in SWAPS.names[c_old.tag]

    def position(example: Example, index: int, edge: int):  # ("name", k, first/last word of it) or ("word", n)
        for k, c in enumerate(chunks(example.tags, LABELS)):
            if c.start <= index <= c.end:
                return ("name", k, index == (c.start, c.end)[edge])
        return ("word", _outside_index(example, index))

    pairs = list(zip(ex.tasks, new.tasks)) + [p for a, b in zip(ex.arguments, new.arguments) for p in zip(a, b)]
    assert len(pairs) == len(ex.tasks) + sum(map(len, ex.arguments))
    for (s, e, label), (s2, e2, label2) in pairs:
        assert label == label2 and 0 <= s2 <= e2 < len(new.tokens)
        assert position(ex, s, 0) == position(new, s2, 0) and position(ex, e, 1) == position(new, e2, 1)


def _outside_index(ex: Example, index: int) -> int:
    inside = {i for c in chunks(ex.tags, LABELS) for i in range(c.start, c.end + 1)}
    return sum(1 for i in range(index) if i not in inside)


def test_a_name_cut_by_a_span_boundary_is_never_swapped():
    # "the coffee mug": an argument ends on "coffee", inside the name, so no replacement has a place for its end.
    ex = Example(["take", "the", "coffee", "mug"], [(0, 0, 1)], [[(1, 2, 2)]],
                 [0, 0, B["cup"], I["cup"]])
    assert all(SWAPS.swap(ex, random.Random(k), 1.0) is ex for k in range(20))
    whole = Example(["take", "the", "coffee", "mug"], [(0, 0, 1)], [[(1, 3, 2)]], [0, 0, B["cup"], I["cup"]])
    swapped = [SWAPS.swap(whole, random.Random(k), 1.0) for k in range(20)]
    assert any(s.tokens == ["take", "the", "mug"] and s.arguments == [[(1, 2, 2)]] for s in swapped)


def test_probability_zero_swaps_nothing_and_one_swaps_every_free_name():
    ex = Example(["put", "the", "cup", "on", "the", "table"], [(0, 0, 1)], [[(2, 2, 2), (5, 5, 3)]],
                 [0, 0, B["cup"], 0, 0, B["table"]])
    assert all(SWAPS.swap(ex, random.Random(k), 0.0) is ex for k in range(20))
    cups, tables = set(), set()
    for k in range(40):  # at 1, each name is redrawn from its class (drawing itself leaves it as it was)
        new = SWAPS.swap(ex, random.Random(k), 1.0)
        (cup, table) = chunks(new.tags, LABELS)
        cups.add(tuple(new.tokens[cup.start: cup.end + 1]))
        tables.add(tuple(new.tokens[table.start: table.end + 1]))
    assert cups == set(SWAPS.names[B["cup"]]) and tables == set(SWAPS.names[B["table"]])


# Swaps across the classes of an argument type (train.augment_classes = "role"): a Theme's cup may become a
# table only if the training split grounds a table in some Theme.
THEME, GOAL = 2, 3
ROLE_SWAPS = NameSwaps(dict(SWAPS.names) | {B["chair"]: [("chair",)]}, LABELS,
                       {THEME: [B["cup"], B["chair"]], GOAL: [B["table"], B["sofa"], B["chair"]]})


@st.composite
def role_examples(draw):
    ex = draw(examples())
    labels = [[(s, e, draw(st.sampled_from([THEME, GOAL]))) for s, e, _ in args] for args in ex.arguments]
    return Example(ex.tokens, ex.tasks, labels, ex.tags)


@settings(max_examples=300, deadline=None)
@given(role_examples(), st.integers(0, 10_000))
def test_a_role_swap_draws_a_class_of_the_argument_type_around_the_name_and_keeps_every_other_word(ex, seed):
    new = ROLE_SWAPS.swap(ex, random.Random(seed), 1.0)
    assert len(new.tokens) == len(new.tags) and _outside(new) == _outside(ex)
    old_chunks, new_chunks = chunks(ex.tags, LABELS), chunks(new.tags, LABELS)
    assert len(old_chunks) == len(new_chunks)
    spans = [a for args in ex.arguments for a in args]
    for c_old, c_new in zip(old_chunks, new_chunks):
        words = tuple(new.tokens[c_new.start: c_new.end + 1])
        if c_new.tag == c_old.tag and words == tuple(ex.tokens[c_old.start: c_old.end + 1]):
            continue  # not swapped (or drew itself)
        around = [a for a in spans if a[0] <= c_old.start and c_old.end <= a[1]]
        width = min(e - s for s, e, _ in around)
        allowed = {t for s, e, role in around if e - s == width for t in ROLE_SWAPS.roles[role]}
        assert c_new.tag in allowed and words in ROLE_SWAPS.names[c_new.tag]
    for (s, e, label), (s2, e2, label2) in zip([a for args in ex.arguments for a in args],
                                               [a for args in new.arguments for a in args]):
        assert label == label2 and 0 <= s2 <= e2 < len(new.tokens)


def test_a_role_swap_changes_the_class_and_its_tags_and_leaves_names_outside_arguments_alone():
    # "put the cup on the table": the cup is a Theme, the table a Goal; "the sofa" is in no argument.
    ex = Example(["put", "the", "cup", "on", "the", "table", "near", "the", "sofa"], [(0, 0, 1)],
                 [[(1, 2, THEME), (4, 5, GOAL)]], [0, 0, B["cup"], 0, 0, B["table"], 0, 0, B["sofa"]])
    seen = {}
    for k in range(60):
        new = ROLE_SWAPS.swap(ex, random.Random(k), 1.0)
        cup, table, sofa = chunks(new.tags, LABELS)
        seen.setdefault("theme", set()).add(cup.tag)
        seen.setdefault("goal", set()).add(table.tag)
        assert new.tokens[sofa.start:] == ["sofa"] and sofa.tag == B["sofa"]
        assert new.arguments[0][0] == (1, cup.end, THEME) and new.arguments[0][1][1] == table.end
        if cup.tag == B["chair"]:
            assert new.tokens[cup.start: cup.end + 1] == ["chair"] and new.tags[cup.start] == B["chair"]
    assert seen == {"theme": {B["cup"], B["chair"]}, "goal": {B["table"], B["sofa"], B["chair"]}}


def test_role_swaps_are_built_from_the_argument_types_the_training_split_grounds():
    seen = [Example(["take", "the", "cup"], [(0, 0, 1)], [[(1, 2, THEME)]], [0, 0, B["cup"]]),
            Example(["go", "to", "the", "couch"], [(0, 0, 1)], [[(2, 3, GOAL)]], [0, 0, 0, B["sofa"]])]
    swaps = NameSwaps.build(LABELS, seen, "role")
    assert swaps.roles == {THEME: [B["cup"]], GOAL: [B["sofa"]]}
    assert ("cd",) in swaps.names[LABELS.tags.index("B-cd")]  # a class with one name counts across classes
    assert NameSwaps.build(LABELS, seen).roles is None

from hypothesis import given
from hypothesis import strategies as st

from strategies import CLASSES, bio_tags
from tage_data.grounding import bio_problems, chunks, grounding_of, tags_from_chunks
from tage_data.model import GroundingLayer, Span


def S(a, b):
    return Span(start=a, end=b)


@given(st.integers(1, 15).flatmap(bio_tags))
def test_chunks_rebuild_the_tags(tags):
    rebuilt, conflicts = tags_from_chunks(len(tags), [(c.span, c.label) for c in chunks(tags)])
    assert rebuilt == tags and conflicts == []
    assert bio_problems(tags, frozenset(CLASSES)) == []


def test_bio_problems():
    probs = bio_problems(["O", "I-cup", "B-cup", "I-mug", "X", "B-nope"], frozenset({"cup", "mug"}))
    assert [(p.index, p.code) for p in probs] == [(1, "TG403"), (3, "TG403"), (4, "TG401"), (5, "TG402")]


def test_nested_arguments_share_one_chunk():
    # "the master bedroom": coGoal 1-2 and Area 2-2 both ground to bedroom
    tags, conflicts = tags_from_chunks(3, [(S(1, 2), "bedroom"), (S(2, 2), "bedroom")])
    assert tags == ("O", "O", "B-bedroom") and conflicts == []
    layer = GroundingLayer(vocabulary="v@1", tags=tags)
    assert grounding_of(layer, S(1, 2)) == grounding_of(layer, S(2, 2)) == "bedroom"
    assert grounding_of(layer, S(0, 1)) == "unk"


def test_conflicting_groundings_are_reported():
    _, conflicts = tags_from_chunks(3, [(S(0, 1), "cup"), (S(1, 2), "table")])
    assert [(c[0], c[1]) for c in conflicts] == [(S(1, 2), "table")]
    _, conflicts = tags_from_chunks(3, [(S(0, 2), "unk"), (S(1, 1), "cup")])
    assert conflicts and conflicts[0][1] == "unk"


def test_unk_is_never_tagged():
    tags, _ = tags_from_chunks(2, [(S(0, 1), "unk")])
    assert tags == ("O", "O")

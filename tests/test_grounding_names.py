"""`tage validate --grounding-names`: chunks whose words name another class (TG407), misspell their class's
name (TG408) or sit beside it (TG409). The sentences are written for these tests."""

from __future__ import annotations

import json

from hypothesis import given, settings
from hypothesis import strategies as st

from tage_data.class_names import NameTable, singulars
from tage_data.corpus import write_corpus
from tage_data.grounding_names import edit_distance, grounding_name_findings
from tage_data.model import Argument, GroundingLayer, Instruction, Span, Task

VOCAB = "tage-release@1"
TABLE = NameTable.of(VOCAB)


def _ins(text: str, tags: dict[int, str], id: str = "g/1", split: str = "train") -> Instruction:
    """``tags``: token -> "B-x" or "I-x"; one Picking task whose Theme is the last word."""
    tokens = tuple(text.split())
    n = len(tokens)
    return Instruction(id=id, text=text, tokens=tokens, split=split,
                       tasks=(Task(span=Span(start=0, end=0), type="Picking",
                                   arguments=(Argument(span=Span(start=n - 1, end=n - 1), type="Theme"),)),),
                       grounding=(GroundingLayer(vocabulary=VOCAB, tags=tuple(tags.get(i, "O") for i in range(n))),))


def _codes(ins: Instruction) -> list[tuple[str, str]]:
    return [(f.code, f.text) for f in grounding_name_findings(ins, lambda key: TABLE if key == VOCAB else None)]


def test_a_chunk_that_names_its_class_is_left_alone_plural_or_not():
    assert _codes(_ins("take the red cup", {2: "B-cup", 3: "I-cup"})) == []
    assert _codes(_ins("take the cups", {2: "B-cup"})) == []
    assert _codes(_ins("take the glasses", {2: "B-glass"})) == []
    assert _codes(_ins("take the alarm clock", {2: "B-alarm_clock", 3: "I-alarm_clock"})) == []


def test_words_that_name_no_class_are_a_convention_not_a_finding():
    # "me" grounded person, "safe" grounded drawer: nothing names them, so nothing contradicts them.
    assert _codes(_ins("bring it to me", {3: "B-person"})) == []
    assert _codes(_ins("open the safe", {2: "B-drawer"})) == []


def test_tg407_the_head_of_the_chunk_names_another_class():
    assert _codes(_ins("put it on the blue block", {4: "B-person", 5: "I-person"})) == [("TG407", "blue block")]
    # a name of another class that is not the chunk's last word is a modifier, not a contradiction
    assert _codes(_ins("switch off the bathroom light", {3: "B-lamp", 4: "I-lamp"})) == []


def test_tg408_a_word_one_letter_from_a_name_of_its_class():
    assert _codes(_ins("take the one closest", {3: "B-closet"})) == [("TG408", "closest")]
    # a compound that adds to a name's front or back is no slip
    assert _codes(_ins("take my iphone", {2: "B-cellphone"})) == []


def test_tg409_the_name_of_the_class_is_the_ungrounded_word_beside_the_chunk():
    assert _codes(_ins("this is a wooden table", {3: "B-table"})) == [("TG409", "wooden")]
    assert _codes(_ins("the table wooden", {2: "B-table"})) == [("TG409", "wooden")]
    # the name beside it is grounded as well: two chunks, no finding
    assert _codes(_ins("this is a wooden table", {3: "B-table", 4: "B-table"})) == []
    # TG409 wins over TG407 when both hold ("[bedroom] wall" grounded wall)
    assert _codes(_ins("paint the bedroom wall", {2: "B-wall"})) == [("TG409", "bedroom")]


def test_an_unknown_vocabulary_or_a_layer_of_the_wrong_length_gives_nothing_here():
    ins = _ins("put it on the blue block", {4: "B-person", 5: "I-person"})
    assert grounding_name_findings(ins, lambda key: None) == []
    short = ins.model_copy(update={"grounding": (GroundingLayer(vocabulary=VOCAB, tags=("O", "B-person")),)})
    assert grounding_name_findings(short, lambda key: TABLE) == []


@settings(max_examples=200, deadline=None)
@given(st.text(alphabet="abcde", max_size=7), st.text(alphabet="abcde", max_size=7))
def test_edit_distance_is_levenshtein_and_stops_at_its_limit(a, b):
    def full(x, y):
        prev = list(range(len(y) + 1))
        for i, cx in enumerate(x, 1):
            cur = [i] + [0] * len(y)
            for j, cy in enumerate(y, 1):
                cur[j] = min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (cx != cy))
            prev = cur
        return prev[-1]

    d = full(a, b)
    assert edit_distance(a, b, limit=10) == d
    assert edit_distance(a, b, limit=1) == min(d, 2)


def test_singulars_undo_the_regular_plural_endings_only():
    assert "box" in singulars("boxes") and "cup" in singulars("cups") and "berry" in singulars("berries")
    assert singulars("glass") == [] and singulars("bus") == []


def test_the_validator_reports_them_only_when_asked(tmp_path, tage):
    corpus = tmp_path / "c"
    write_corpus(corpus, [_ins("put it on the blue block", {4: "B-person", 5: "I-person"}),
                          _ins("this is a wooden table", {3: "B-table"}, id="g/2"),
                          _ins("take the red cup", {2: "B-cup", 3: "I-cup"}, id="g/3")], name="toy")
    code, out, err = tage("validate", corpus, "--format", "json")
    assert code == 0 and not any(json.loads(x)["code"].startswith("TG40") for x in out.splitlines()), err
    code, out, err = tage("validate", corpus, "--format", "json", "--grounding-names")
    found = [json.loads(x) for x in out.splitlines()]
    assert code == 0, err  # warnings only
    assert [(f["code"], f["id"], f["line"]) for f in found] == [("TG407", "g/1", 1), ("TG409", "g/2", 2)]
    assert all(f["severity"] == "warning" and f["file"].endswith("train.jsonl") and f.get("fix") for f in found)

"""The suggestion layer (tage_data/suggestions.py): its round trip, accepting and rejecting, and its checks."""

from __future__ import annotations

import json
from pathlib import Path

from hypothesis import given
from hypothesis import strategies as st

from strategies import INV, VOCAB, bio_tags, instructions, spans
from tage_data.corpus import dump_instruction, iter_records, parse_line, write_corpus
from tage_data.model import Argument, GroundingLayer, Instruction, Span, Status, Task
from tage_data.suggestions import (Ref, SuggestedArgument, SuggestedChunk, SuggestedTask, SuggestionLayer,
                                   SuggestionModel, accept, accept_all, as_suggestions, check_suggestions, element,
                                   pending, reject, with_suggestions, without_suggestions)

ROOT = Path(__file__).resolve().parents[1]
MODEL = SuggestionModel(name="tage-model:test/best", sha256="0123456789abcdef" * 4, calibrated=True)
scores = st.floats(0.0, 1.0, allow_nan=False)


@st.composite
def layers(draw, n: int, vocabulary: str = VOCAB.key) -> SuggestionLayer:
    arg = st.builds(SuggestedArgument, span=spans(n), type=st.sampled_from(INV.argument_types), score=scores)
    task = st.builds(SuggestedTask, span=spans(n), type=st.sampled_from(INV.task_types), score=scores,
                     arguments=st.lists(arg, max_size=3).map(tuple))
    from tage_data.grounding import chunks

    found = tuple(SuggestedChunk(span=c.span, label=c.label, score=draw(scores)) for c in chunks(draw(bio_tags(n))))
    tasks = tuple(draw(st.lists(task, max_size=4)))
    return SuggestionLayer(model=MODEL, score=draw(scores), vocabulary=vocabulary, tasks=tasks, chunks=found)


@st.composite
def suggested(draw):
    """An instruction (any status, its own tasks and grounding) carrying a random suggestion layer."""
    ins = draw(instructions(with_grounding=draw(st.booleans())))
    return with_suggestions(ins, draw(layers(len(ins.tokens))))


def _no_modifiers(ins: Instruction) -> Instruction:
    return ins.model_copy(update={"tasks": tuple(t.model_copy(update={"arguments": tuple(
        a.model_copy(update={"modifiers": ()}) for a in t.arguments)}) for t in ins.tasks)})


# -- the layer on an instruction ------------------------------------------------------------------------------
@given(suggested())
def test_a_layer_round_trips_through_the_canonical_line(ins):
    line = dump_instruction(ins)
    back = parse_line(line, "x.jsonl", 1)
    assert back == ins and dump_instruction(back) == line
    assert json.loads(line)["suggestions"]["model"]["sha256"] == MODEL.sha256


def test_a_corpus_with_suggestions_is_written_and_read_back(tmp_path):
    ins = with_suggestions(Instruction(id="q/1", text="pick up the cup", tokens=("pick", "up", "the", "cup"), split="train"),
                           SuggestionLayer(model=MODEL, score=0.4, vocabulary=VOCAB.key,
                                           tasks=(SuggestedTask(span=Span(start=0, end=1), type="Picking", score=0.4),)))
    write_corpus(tmp_path / "c", [ins], name="q")
    [rec] = list(iter_records(tmp_path / "c"))
    assert rec.instruction == ins and rec.line == 1


@given(suggested())
def test_without_suggestions_is_the_plain_instruction(ins):
    plain = without_suggestions(ins)
    assert type(plain) is Instruction and plain.suggestions is None
    assert "suggestions" not in json.loads(dump_instruction(plain))
    assert plain.tasks == ins.tasks and plain.grounding == ins.grounding and plain.status == ins.status


# -- accepting -------------------------------------------------------------------------------------------------
@given(suggested(), st.randoms(use_true_random=False))
def test_accepting_all_one_by_one_then_undoing_gives_back_the_instruction(ins, rnd):
    """As the annotator does it: every accepted suggestion is an edit whose undo record is the instruction before
    it (accept never changes what it is given); undoing them all gives back the instruction, layer included."""
    original = dump_instruction(ins)
    refs = pending(ins)
    rnd.shuffle(refs)
    states = [ins]
    for ref in refs:
        states.append(accept(states[-1], ref))
    assert pending(states[-1]) == []
    assert states[-1].suggestions == ins.suggestions  # accepting never changes the layer
    while len(states) > 1:  # undo
        states.pop()
    assert dump_instruction(states[0]) == original and states[0] == ins


@given(suggested(), st.randoms(use_true_random=False))
def test_the_order_of_accepting_does_not_matter(ins, rnd):
    refs = pending(ins)
    rnd.shuffle(refs)
    one_by_one = ins
    for ref in refs:
        one_by_one = accept(one_by_one, ref)
    assert accept_all(one_by_one) == accept_all(ins)


@given(instructions(), st.booleans())
def test_accepting_all_of_a_perfect_models_suggestions_gives_gold(gold, had_tasks):
    """A model that suggests exactly the gold tasks, arguments and chunks: accepting all of it, from an
    instruction with no annotation, gives gold (modifiers are outside what a model suggests)."""
    gold = _no_modifiers(gold)
    empty = gold.model_copy(update={"tasks": (), "grounding": ()})
    start = with_suggestions(empty, as_suggestions(gold, MODEL, VOCAB.key))
    done = accept_all(start)
    assert without_suggestions(done) == gold
    assert pending(done) == []
    # and accepting what is already there changes nothing
    assert accept_all(with_suggestions(gold, as_suggestions(gold, MODEL, VOCAB.key))) == \
        with_suggestions(gold, as_suggestions(gold, MODEL, VOCAB.key))


def test_accepting_an_argument_accepts_its_task_first_and_keeps_the_layers_order():
    tokens = tuple("take the apple and put it on the table".split())
    layer = SuggestionLayer(model=MODEL, score=0.3, vocabulary=VOCAB.key, tasks=(
        SuggestedTask(span=Span(start=0, end=0), type="Picking", score=0.9,
                      arguments=(SuggestedArgument(span=Span(start=2, end=2), type="Theme", score=0.8),)),
        SuggestedTask(span=Span(start=4, end=4), type="Placing", score=0.7, arguments=(
            SuggestedArgument(span=Span(start=2, end=2), type="Theme", score=0.6),
            SuggestedArgument(span=Span(start=8, end=8), type="Goal", score=0.3)))),
        chunks=(SuggestedChunk(span=Span(start=8, end=8), label="table", score=0.5),))
    ins = with_suggestions(Instruction(id="a", text=" ".join(tokens), tokens=tokens), layer)
    step = accept(ins, Ref(task=1, argument=1))  # the Goal of Placing: Placing comes with it, without its Theme
    assert step.tasks == (Task(span=Span(start=4, end=4), type="Placing", arguments=(
        Argument(span=Span(start=8, end=8), type="Goal"),)),)
    assert pending(step) == [Ref(task=0), Ref(task=0, argument=0), Ref(task=1, argument=0), Ref(chunk=0)]
    step = accept(step, Ref(task=0))  # Picking goes before Placing, as in the layer
    step = accept(step, Ref(task=1, argument=0))  # Theme goes before Goal
    assert [t.type for t in step.tasks] == ["Picking", "Placing"]
    assert [a.type for a in step.tasks[1].arguments] == ["Theme", "Goal"]
    assert accept(step, Ref(task=1, argument=0)) == step  # taken: nothing changes
    step = accept(step, Ref(chunk=0))
    assert step.grounding == (GroundingLayer(vocabulary=VOCAB.key, tags=("O",) * 8 + ("B-table",)),)
    assert element(step, Ref(task=1, argument=1)).score == 0.3


def test_a_deleted_accepted_task_is_suggested_again():
    tokens = ("open", "the", "fridge")
    layer = SuggestionLayer(model=MODEL, score=0.9, tasks=(SuggestedTask(span=Span(start=0, end=0), type="Opening", score=0.9),))
    ins = accept(with_suggestions(Instruction(id="a", text="open the fridge", tokens=tokens), layer), Ref(task=0))
    assert pending(ins) == []
    assert pending(ins.model_copy(update={"tasks": ()})) == [Ref(task=0)]


def test_an_accepted_chunk_cuts_the_chunk_it_overlaps_cleanly():
    tokens = ("the", "coffee", "table", "lamp")
    layer = SuggestionLayer(model=MODEL, score=0.5, vocabulary=VOCAB.key,
                            chunks=(SuggestedChunk(span=Span(start=1, end=1), label="cup", score=0.5),))
    ins = Instruction(id="a", text=" ".join(tokens), tokens=tokens,
                      grounding=(GroundingLayer(vocabulary=VOCAB.key, tags=("O", "B-table", "I-table", "I-table")),))
    out = accept(with_suggestions(ins, layer), Ref(chunk=0))
    assert out.grounding[0].tags == ("O", "B-cup", "B-table", "I-table")


@given(suggested(), st.data())
def test_rejecting_removes_exactly_that_suggestion(ins, data):
    refs = pending(ins)
    if not refs:
        return
    ref = data.draw(st.sampled_from(refs))
    out = reject(ins, ref)
    assert out.tasks == ins.tasks and out.grounding == ins.grounding
    before, after = ins.suggestions, out.suggestions
    if ref.chunk is not None:
        assert len(after.chunks) == len(before.chunks) - 1 and after.tasks == before.tasks
    elif ref.argument is None:
        assert after.tasks == before.tasks[:ref.task] + before.tasks[ref.task + 1:]
    else:
        assert len(after.tasks[ref.task].arguments) == len(before.tasks[ref.task].arguments) - 1
        assert after.tasks[:ref.task] == before.tasks[:ref.task] and after.chunks == before.chunks


def test_a_ref_names_one_element():
    for bad in ({}, {"task": 0, "chunk": 0}, {"argument": 1}, {"chunk": 0, "argument": 0}):
        try:
            Ref(**bad)
        except ValueError:
            continue
        raise AssertionError(f"Ref(**{bad}) was accepted")


# -- checks ------------------------------------------------------------------------------------------------------
@given(instructions())
def test_a_perfect_models_layer_is_clean(gold):
    ins = with_suggestions(gold.model_copy(update={"status": Status.todo}), as_suggestions(gold, MODEL, VOCAB.key))
    codes = {f.code for f in check_suggestions(ins, INV)}
    assert codes <= {"TG906"}  # gold itself may repeat a task or an argument (TG302/TG303 there)


def test_the_checks_find_every_kind_of_problem():
    tokens = ("put", "it", "there")
    layer = SuggestionLayer(model=MODEL, score=0.1, vocabulary=VOCAB.key, tasks=(
        SuggestedTask(span=Span(start=0, end=5), type="Placing", score=0.5),
        SuggestedTask(span=Span(start=0, end=0), type="Flying", score=0.5, arguments=(
            SuggestedArgument(span=Span(start=1, end=1), type="Theme", score=0.5),
            SuggestedArgument(span=Span(start=1, end=1), type="Theme", score=0.5)))),
        chunks=(SuggestedChunk(span=Span(start=1, end=2), label="cup", score=0.2),
                SuggestedChunk(span=Span(start=2, end=2), label="spaceship", score=0.2)))
    ins = with_suggestions(Instruction(id="a", text="put it there", tokens=tokens), layer)
    found = check_suggestions(ins, INV)
    assert {f.code for f in found} == {"TG901", "TG902", "TG903", "TG905", "TG906"}
    assert all(f.severity in ("error", "warning") and "tage-model:test/best" in f.message for f in found)
    unknown = with_suggestions(ins, SuggestionLayer(model=MODEL, score=0.1, vocabulary="nope@1", chunks=layer.chunks[:1]))
    assert [f.code for f in check_suggestions(unknown, INV)] == ["TG904"]
    done = with_suggestions(Instruction(id="b", text="put it there", tokens=tokens, status=Status.done),
                            SuggestionLayer(model=MODEL, score=0.5, tasks=(SuggestedTask(span=Span(start=0, end=0),
                                                                                         type="Placing", score=0.5),)))
    assert [f.code for f in check_suggestions(done, INV)] == ["TG907"]
    assert check_suggestions(Instruction(id="c", text="x", tokens=("x",)), INV) == []


def test_a_layer_with_a_bad_sha256_or_score_is_refused():
    line = dump_instruction(with_suggestions(Instruction(id="a", text="x", tokens=("x",)),
                                             SuggestionLayer(model=MODEL, score=0.5)))
    for old, new in ((MODEL.sha256, "abc"), ('"score":0.5', '"score":1.5')):
        try:
            parse_line(line.replace(old, new), "f.jsonl", 3)
        except Exception as e:  # noqa: BLE001 - the type is checked below
            assert type(e).__name__ == "InputError" and "f.jsonl:3" in str(e)
        else:
            raise AssertionError(f"{new} was accepted")


def test_the_layer_is_a_field_of_the_data_model_and_exports_ignore_it():
    assert "suggestions" in Instruction.model_fields
    ins = with_suggestions(Instruction(id="a", text="open it", tokens=("open", "it")), SuggestionLayer(
        model=MODEL, score=0.5, tasks=(SuggestedTask(span=Span(start=0, end=0), type="Opening", score=0.5),)))
    assert type(ins) is Instruction and parse_line(dump_instruction(ins), "x", 1) == ins
    assert accept_all(ins).tasks[0].type == "Opening" and without_suggestions(ins).suggestions is None


def test_the_validator_checks_the_layer_with_file_and_line(tmp_path, tage):
    ok = with_suggestions(Instruction(id="q/1", text="open it", tokens=("open", "it"), split="train"), SuggestionLayer(
        model=MODEL, score=0.5, tasks=(SuggestedTask(span=Span(start=0, end=0), type="Opening", score=0.5),)))
    bad = with_suggestions(ok.model_copy(update={"id": "q/2"}), SuggestionLayer(
        model=MODEL, score=0.5, tasks=(SuggestedTask(span=Span(start=0, end=5), type="Opening", score=0.5),)))
    write_corpus(tmp_path / "c", [ok, bad], name="q")
    r = tage("validate", tmp_path / "c", "--format", "json")
    found = [json.loads(line) for line in r.out.splitlines()]
    assert r.code == 1 and [(f["code"], f["line"], f["id"]) for f in found] == [("TG901", 2, "q/2")]

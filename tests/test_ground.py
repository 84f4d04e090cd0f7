"""Grounding regeneration (tage ground): evidence from old layers and lexicons, review marking, idempotence."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tage_data.corpus import dump_instruction, read_instructions, write_corpus
from tage_data.errors import InputError
from tage_data.grounding import grounding_of, tags_from_chunks
from tage_data.inventory import load_vocabulary
from tage_data.model import Argument, GroundingLayer, Instruction, Span, Status, Task
from tage_data.regrounding import GroundReport, Regrounder, ground_corpus, reground

pytestmark = pytest.mark.extra("nlp")

ROOT = Path(__file__).resolve().parents[1]
RELEASE = ROOT / ".." / "shared" / "corpora" / "tage-release"
OLD = "tage-release@1"

VOCAB = {
    "name": "test-home", "version": "1", "unknown": "unk",
    "classes": [
        {"name": "Couch", "lexicon": ["sofa", "couch", "love seat"], "maps_from": [f"{OLD}:sofa"]},
        {"name": "Mug", "lexicon": ["mug", "coffee mug"], "maps_from": [f"{OLD}:cup"]},
        {"name": "Cup", "lexicon": ["cup", "teacup"], "maps_from": [f"{OLD}:cup"]},
        {"name": "DiningTable", "lexicon": ["table", "dining table"], "maps_from": [f"{OLD}:table"]},
        {"name": "CoffeeTable", "lexicon": ["coffee table"], "maps_from": [f"{OLD}:table"]},
        {"name": "Knife", "lexicon": ["knife"], "maps_from": [f"{OLD}:knife"]},
        {"name": "ButterKnife", "lexicon": ["butter knife"], "maps_from": [f"{OLD}:knife"]},
    ],
}


@pytest.fixture(scope="module")
def vocab_path(tmp_path_factory) -> str:
    p = tmp_path_factory.mktemp("vocab") / "test-home.json"
    p.write_text(json.dumps(VOCAB))
    return str(p)


@pytest.fixture(scope="module")
def grounder(vocab_path) -> Regrounder:
    return Regrounder(load_vocabulary(vocab_path))


def make(text: str, args: list[tuple[int, int, str]], old: list[tuple[int, int, str]] | None = None,
         status: Status = Status.done, id: str = "t/1") -> Instruction:
    tokens = tuple(text.split())
    grounding = ()
    if old is not None:
        tags, _ = tags_from_chunks(len(tokens), [(Span(start=s, end=e), c) for s, e, c in old])
        grounding = (GroundingLayer(vocabulary=OLD, tags=tags),)
    task = Task(span=Span(start=0, end=0), type="Placing",
                arguments=tuple(Argument(span=Span(start=s, end=e), type=t) for s, e, t in args))
    return Instruction(id=id, text=text, tokens=tokens, tasks=(task,), grounding=grounding, status=status)


def labels(ins: Instruction, vocab: str = "test-home") -> list[str]:
    layer = ins.layer(vocab)
    return [grounding_of(layer, a.span) for t in ins.tasks for a in t.arguments]


def test_old_class_carried_through_maps_from(grounder):
    ins = make("put it on the sofa", [(4, 4, "Goal")], old=[(4, 4, "sofa")])
    new, outcome = grounder.ground(ins)
    assert labels(new) == ["Couch"] and outcome.arguments[0].how == "map+lexicon"
    assert new.status == Status.done and not outcome.needs_review


def test_lexicon_lemmas_plurals_and_multiword(grounder):
    ins = make("put the mugs on the coffee table", [(2, 2, "Theme"), (5, 6, "Goal")])
    new, outcome = grounder.ground(ins)
    assert labels(new) == ["Mug", "CoffeeTable"]
    assert [a.how for a in outcome.arguments] == ["lexicon", "lexicon"]
    assert new.layer("test-home").tags == ("O", "O", "B-Mug", "O", "O", "B-CoffeeTable", "I-CoffeeTable")


def test_one_to_many_map_narrowed_by_words_else_ambiguous(grounder):
    narrowed, _ = grounder.ground(make("grab the butter knife", [(2, 3, "Theme")], old=[(2, 3, "knife")]))
    assert labels(narrowed) == ["ButterKnife"]
    ins = make("grab the shiny one", [(2, 3, "Theme")], old=[(2, 3, "cup")])
    new, outcome = grounder.ground(ins)
    assert labels(new) == ["unk"]
    assert outcome.arguments[0].how == "ambiguous" and outcome.arguments[0].candidates == ("Cup", "Mug")
    assert new.status == Status.needs_review
    assert any(n.startswith("ground test-home@1: review 'shiny one' ambiguous") for n in new.notes)


def test_grounded_before_but_no_counterpart_is_ungrounded(grounder):
    report = GroundReport("test-home@1")
    ins = make("go to the kitchen", [(3, 3, "Goal")], old=[(3, 3, "kitchen")])
    (new,) = list(reground([ins], str(Path(grounder.vocabulary.path)), report))
    assert labels(new) == ["unk"] and new.status == Status.needs_review
    assert report.lost_classes == {f"{OLD}:kitchen": 1}
    assert report.reviews[0].as_dict()["ungrounded"][0]["phrase"] == "kitchen"
    assert report.old_grounded == 1 and report.old_grounded_kept == 0


def test_unk_before_stays_unk_and_object_words_without_layer_are_flagged(grounder):
    ins = make("turn left", [(1, 1, "Manner")], old=[])
    new, outcome = grounder.ground(ins)
    assert outcome.arguments[0].how == "unk" and new.status == Status.done
    no_layer = make("open the wardrobe", [(2, 2, "Container_portal")])
    new, outcome = grounder.ground(no_layer)
    assert outcome.arguments[0].how == "ungrounded" and new.status == Status.needs_review


def test_task_layer_and_old_layers_untouched(grounder):
    ins = make("put the mug on the sofa", [(2, 2, "Theme"), (5, 5, "Goal")], old=[(2, 2, "cup"), (5, 5, "sofa")])
    new, _ = grounder.ground(ins)
    assert new.tasks == ins.tasks and new.text == ins.text and new.tokens == ins.tokens
    assert new.layer(OLD) == ins.layer(OLD)
    assert [g.vocabulary for g in new.grounding] == [OLD, "test-home@1"]


def test_keep_existing_keeps_hand_corrections(vocab_path):
    keeper = Regrounder(load_vocabulary(vocab_path), keep_existing=True)
    ins = make("grab the shiny one", [(2, 3, "Theme")], old=[(2, 3, "cup")])
    first, outcome = keeper.ground(ins)
    assert outcome.arguments[0].how == "ambiguous"
    fixed_tags = ("O", "O", "B-Mug", "I-Mug")  # an annotator decides: it is a mug
    fixed = first.model_copy(update={"grounding": (first.grounding[0], GroundingLayer(vocabulary="test-home@1",
                                                                                        tags=fixed_tags)),
                                     "status": Status.done})
    again, outcome = keeper.ground(fixed)
    assert outcome.arguments[0].how == "kept" and labels(again) == ["Mug"]
    assert again.status == Status.done and again.layer("test-home").tags == fixed_tags
    assert not any(n.startswith("ground test-home@1") for n in again.notes)
    assert keeper.ground(again)[0] == again


def test_no_tasks_never_marked_needs_review(grounder):
    ins = Instruction(id="x", text="hello robot", tokens=("hello", "robot"), status=Status.todo)
    new, _ = grounder.ground(ins)
    assert new.status == Status.todo and new.layer("test-home").tags == ("O", "O")


WORDS = ["the", "mug", "mugs", "sofa", "coffee", "table", "knife", "butter", "red", "kitchen", "cup"]
OLD_CLASSES = ["cup", "sofa", "table", "knife", "kitchen"]


@st.composite
def instructions(draw):
    tokens = draw(st.lists(st.sampled_from(WORDS), min_size=1, max_size=8))
    n = len(tokens)
    spans = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, 2)), max_size=4))
    args = [(s, min(n - 1, s + w), draw(st.sampled_from(["Theme", "Goal", "Manner"]))) for s, w in spans]
    old = None
    if draw(st.booleans()):
        old = [(s, e, draw(st.sampled_from(OLD_CLASSES))) for s, e, _ in args if draw(st.booleans())]
    return make(" ".join(tokens), args, old=old, status=draw(st.sampled_from(list(Status))))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(instructions())
def test_regrounding_is_idempotent(grounder, ins):
    once, _ = grounder.ground(ins)
    twice, _ = grounder.ground(once)
    assert twice == once
    assert once.tasks == ins.tasks
    assert len(once.layer("test-home").tags) == len(ins.tokens)


def test_vocabulary_problems_are_clear(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"name": "bad", "version": "1", "classes": [{"name": "A", "maps_from": ["sofa"]}]}))
    with pytest.raises(InputError) as e:
        Regrounder(load_vocabulary(str(bad)))
    assert "maps_from" in e.value.message and "'sofa'" in e.value.message
    unknown = tmp_path / "unknown.json"
    unknown.write_text(json.dumps({"name": "u", "version": "1", "classes": [{"name": "A", "maps_from": ["nope@3:x"]}]}))
    with pytest.raises(InputError) as e:
        Regrounder(load_vocabulary(str(unknown)))
    assert "nope@3" in e.value.message
    lone = tmp_path / "lone.json"
    lone.write_text(json.dumps({"name": "l", "version": "1", "classes": [{"name": "Sofa", "lexicon": "couch"}]}))
    with pytest.raises(InputError) as e:
        Regrounder(load_vocabulary(str(lone)))
    assert "list of strings" in e.value.message and e.value.file == str(lone)


def cli(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "200"}
    return subprocess.run([sys.executable, "-m", "tage_data.cli", *args], capture_output=True, text=True, env=env,
                          cwd=ROOT, timeout=120)


def test_cli_writes_corpus_and_report(tmp_path, vocab_path):
    src = tmp_path / "in"
    write_corpus(src, [make("put the mug on the sofa", [(2, 2, "Theme"), (5, 5, "Goal")], old=[(2, 2, "cup")], id="a"),
                       make("go to the kitchen", [(3, 3, "Goal")], old=[(3, 3, "kitchen")], id="b")], name="tiny")
    out = tmp_path / "out"
    r = cli("ground", str(src), "--vocabulary", vocab_path, "-o", str(out))
    assert r.returncode == 0, r.stderr
    got = {i.id: i for i in read_instructions(out)}
    assert labels(got["a"]) == ["Mug", "Couch"] and got["b"].status == Status.needs_review
    lines = [json.loads(x) for x in (out / "grounding-report.jsonl").read_text().splitlines()]
    assert lines[0]["summary"]["needs_review"] == 1 and lines[1]["id"] == "b"
    assert "b: 'kitchen' ungrounded" in r.stderr
    r = cli("ground", str(src), "--vocab", "no-such-vocab", "-o", str(tmp_path / "o2"))  # the short alias
    assert r.returncode == 2 and "unknown detector vocabulary" in r.stderr and not (tmp_path / "o2").exists()
    r = cli("ground", str(src), "--vocab", vocab_path, "-o", str(src))
    assert r.returncode == 2 and "output is the input" in r.stderr


def test_shipped_vocabulary_is_well_formed():
    vocab = load_vocabulary("alfred-objects")
    grounder = Regrounder(vocab)
    old = load_vocabulary(OLD)
    for (key, cls), targets in grounder.class_map.targets.items():
        assert key == OLD and cls in old and targets <= vocab.class_names
    assert all(c.lexicon for c in vocab.classes)


@pytest.mark.skipif(not (RELEASE / "data").is_dir(), reason="tagE release not in ../shared")
def test_release_coverage_and_no_new_validation_errors(tmp_path):
    from tage_data.converters.release import import_release
    from tage_data.validator import ValidationSummary, validate_paths

    imported = tmp_path / "release"
    import_release(RELEASE, imported)
    out = tmp_path / "alfred"
    report = ground_corpus(imported, "alfred-objects", out)
    assert report.instructions == 1942 and report.old_grounded > 3000
    assert report.coverage_of_old > 0.7  # docs/grounding.md quotes the measured figure

    def errors(path):
        return sorted((f.code, f.message) for f in validate_paths([path], None, ValidationSummary())
                      if f.severity == "error")

    assert [c for c, _ in errors(out)] == [c for c, _ in errors(imported)]  # nothing new, only the release's own
    again = tmp_path / "again"
    ground_corpus(out, "alfred-objects", again)
    assert read_instructions(again) == read_instructions(out)


def test_bad_corpus_line_names_file_and_line_and_writes_nothing(tmp_path, vocab_path):
    src = tmp_path / "in.jsonl"
    good = make("put the mug on the sofa", [(2, 2, "Theme")], id="a").model_dump_json()
    src.write_text(good + "\n" + '{"id": "b", "text": "x"}\n')
    out = tmp_path / "out"
    with pytest.raises(InputError) as e:
        ground_corpus(src, vocab_path, out)
    assert e.value.file == str(src) and e.value.line == 2
    assert not out.exists() and list(tmp_path.iterdir()) == [src]


@pytest.mark.parametrize("split", ["../../X", "ABSOLUTE"])
def test_a_record_whose_split_is_a_path_writes_nothing_anywhere(tmp_path, vocab_path, split):
    victim = tmp_path / "victim"
    write_corpus(victim, [make("put the mug on the sofa", [(2, 2, "Theme")], id="v").model_copy(
        update={"split": "train"})], name="victim")
    before = (victim / "train.jsonl").read_bytes()
    value = str(victim / "train") if split == "ABSOLUTE" else split
    src = tmp_path / "in.jsonl"
    good = dump_instruction(make("put the mug on the sofa", [(2, 2, "Theme")], id="a"))
    src.write_text(good + "\n" + good.replace('"id":"a"', f'"id":"b","split":{json.dumps(value)}') + "\n")
    out = tmp_path / "a" / "b" / "out"
    out.parent.mkdir(parents=True)
    with pytest.raises(InputError) as e:
        ground_corpus(src, vocab_path, out)
    assert e.value.file == str(src) and e.value.line == 2 and "cannot be a file name" in e.value.message
    assert not out.exists() and not (tmp_path / "X.jsonl").exists() and not (tmp_path / "a" / "X.jsonl").exists()
    assert (victim / "train.jsonl").read_bytes() == before


def test_a_vocabulary_file_posing_as_an_installed_one_is_refused(tmp_path):
    fake = tmp_path / "tage-release.json"
    fake.write_text(json.dumps({"name": "tage-release", "version": "1",
                                "classes": [{"name": "cup", "lexicon": ["mug"]}]}))
    src = tmp_path / "in"
    write_corpus(src, [make("put the mug on the sofa", [(2, 2, "Theme")], old=[(2, 2, "cup")], id="a")], name="in")
    with pytest.raises(InputError) as e:
        ground_corpus(src, str(fake), tmp_path / "out")
    assert "installed" in e.value.message and e.value.file == str(fake)
    assert not (tmp_path / "out").exists()
    r = cli("ground", str(src), "--vocabulary", str(fake), "-o", str(tmp_path / "out"))
    assert r.returncode == 2 and "Traceback" not in r.stderr and "not in schemas/vocabularies" not in r.stderr

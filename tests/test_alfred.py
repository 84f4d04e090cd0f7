"""ALFRED -> annotation queue. Fixtures in tests/fixtures/alfred are invented sentences in the real shapes."""

import json
import shutil
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tage_data.converters.alfred import (ImportReport, Selection, balanced_quotas, import_alfred, iter_alfred, iter_trials,
                                         normalise)
from tage_data.corpus import read_instructions, read_manifest
from tage_data.errors import InputError
from tage_data.model import Status
from tage_data.validator import validate_paths

pytestmark = pytest.mark.extra("nlp")

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "alfred"
TREE = FIXTURES / "json_2.1.0"
JSONL = FIXTURES / "annotations.jsonl"
SHARED_ALFRED = Path(__file__).resolve().parents[1] / ".." / "shared" / "corpora" / "alfred"

CUP_TRIAL = "trial_T20000101_000001_000001"
CUP_FILE = TREE / "valid_seen" / "pick_and_place_simple-Cup-None-Shelf-7" / CUP_TRIAL / "traj_data.json"
TEST_FILE = TREE / "tests_seen" / "trial_T20000101_000004_000004" / "traj_data.json"


@pytest.fixture(scope="module")
def tree_queue():
    return list(iter_alfred(TREE))


def by_id(instructions):
    return {i.id: i for i in instructions}


def test_every_task_desc_and_high_desc_becomes_a_todo_instruction(tree_queue):
    # 4 trials, 6 annotations: 6 task_desc + 23 high_descs = 29 sentences; "Walk over to the sink." occurs
    # twice in valid_seen (once with a trailing space) and is folded there, so 28 instructions.
    assert len(tree_queue) == 28
    assert all(i.status is Status.todo and not i.tasks and not i.grounding for i in tree_queue)
    assert Counter(i.split for i in tree_queue) == {"valid_seen": 19, "valid_unseen": 5, "tests_seen": 4}
    ids = [i.id for i in tree_queue]
    assert len(set(ids)) == len(ids)


def test_tokens_are_spacys_and_text_is_them_joined(tree_queue):
    ins = by_id(tree_queue)[f"alfred/valid_seen/{CUP_TRIAL}/0/task_desc"]
    assert ins.tokens == ("Put", "a", "blue", "cup", "on", "the", "shelf", ".")
    assert ins.text == "Put a blue cup on the shelf ."
    assert all(i.text == " ".join(i.tokens) and tuple(i.text.split()) == i.tokens for i in tree_queue)
    heat = by_id(tree_queue)["alfred/valid_seen/trial_T20000101_000002_000002/0/high_descs/2"]
    assert heat.tokens[5:8] == ("microwave", ",", "then")  # spaCy splits the comma off


def test_provenance_names_split_task_trial_annotation_step_and_field(tree_queue):
    ins = by_id(tree_queue)[f"alfred/valid_seen/{CUP_TRIAL}/0/high_descs/3"]
    p = ins.provenance
    assert p.corpus == "alfred" and p.original_id == CUP_TRIAL
    assert p.file == f"valid_seen/pick_and_place_simple-Cup-None-Shelf-7/{CUP_TRIAL}/traj_data.json"
    assert p.extra["split"] == "valid_seen" and p.extra["task"] == "pick_and_place_simple-Cup-None-Shelf-7"
    assert (p.extra["annotation"], p.extra["step"], p.extra["field"]) == (0, 3, "high_descs")
    assert p.extra["task_type"] == "pick_and_place_simple"
    assert p.extra["raw"] == "Place the cup on the  top shelf."  # the crowd's double space is kept here only
    assert ins.tokens == ("Place", "the", "cup", "on", "the", "top", "shelf", ".")
    assert p.extra["pddl_params"]["object_target"] == "Cup" and p.extra["floor_plan"] == "FloorPlan7"


def test_test_split_trials_have_no_task_folder_and_no_task_type(tree_queue):
    tests = [i for i in tree_queue if i.split == "tests_seen"]
    assert {i.provenance.extra["task"] for i in tests} == {None}
    assert {i.provenance.extra["task_type"] for i in tests} == {None}
    assert tests[0].id == "alfred/tests_seen/trial_T20000101_000004_000004/0/task_desc"
    assert tests[0].provenance.file == "tests_seen/trial_T20000101_000004_000004/traj_data.json"


def test_duplicates_fold_within_a_split_with_a_count(tree_queue):
    walks = [i for i in tree_queue if i.text == "Walk over to the sink ."]
    # once per split: valid_seen (folded twice), valid_unseen, tests_seen
    assert sorted(i.split for i in walks) == ["tests_seen", "valid_seen", "valid_unseen"]
    seen = next(i for i in walks if i.split == "valid_seen")
    assert seen.id == f"alfred/valid_seen/{CUP_TRIAL}/0/high_descs/0"  # the first occurrence keeps its id
    assert seen.provenance.extra["count"] == 2
    assert seen.provenance.extra["duplicates"] == [f"alfred/valid_seen/{CUP_TRIAL}/1/high_descs/0"]
    assert seen.provenance.extra["raw"] == "Walk over to the sink. "


def test_normalisation_modes():
    assert normalise("  Walk  over. ", "none") == "  Walk  over. "
    assert normalise("  Walk  over. ", "space") == "Walk over."
    assert normalise("  Walk  over. ", "punct") == "Walk over"
    assert normalise("Put it there!?  ", "punct") == "Put it there"
    assert normalise("...", "punct") == ""
    none = list(iter_alfred(TREE, mode="none"))
    assert len(none) == 29  # the trailing space makes the two sink sentences different
    punct = by_id(iter_alfred(TREE, mode="punct"))
    assert punct[f"alfred/valid_seen/{CUP_TRIAL}/0/task_desc"].tokens[-1] == "shelf"
    assert punct["alfred/valid_seen/trial_T20000101_000002_000002/0/high_descs/3"].text == "Put the egg on the white plate"
    assert "alfred/valid_seen/trial_T20000101_000002_000002/1/high_descs/3" not in punct  # "..." is empty


def test_identity_mode_folds_what_the_validator_calls_the_same_input(tmp_path):
    """``--normalise identity`` compares with tage_data.text.identity_key, the rule of tage validate's TG801-TG803
    and of tage split; ``space`` keeps case and punctuation variants apart."""
    from tage_data.text import identity_key

    trial = {"split": "train", "trial": "t1", "task_type": "pick_and_place_simple",
             "anns": [{"task_desc": "Pick up the cup.", "high_descs": ["pick up the cup", "Pick-up the cup!", "..."]}]}
    source = tmp_path / "annotations.jsonl"
    source.write_text(json.dumps(trial) + "\n")
    texts = {}
    for mode in ("space", "identity"):
        report = import_alfred(source, tmp_path / mode, mode=mode)
        queue = read_instructions(tmp_path / mode)
        texts[mode] = [i.text for i in queue]
        assert report.empty == (1 if mode == "identity" else 0)  # "..." has no word to compare
    assert len({identity_key(t) for t in texts["space"]}) == 2 < len(texts["space"]) == 4
    assert texts["identity"] == ["Pick up the cup ."]  # the first occurrence, tokenised as in space mode
    assert read_instructions(tmp_path / "identity")[0].provenance.extra["count"] == 3


def test_no_fold_keeps_every_sentence():
    out = list(iter_alfred(TREE, fold=False))
    assert len(out) == 29 and {i.provenance.extra["count"] for i in out} == {1}


def test_a_single_file_and_a_split_folder_read_like_the_tree(tree_queue):
    one = list(iter_alfred(CUP_FILE))
    assert [i.id for i in one] == [i.id for i in tree_queue if CUP_TRIAL in i.id]
    split = list(iter_alfred(TREE / "valid_seen"))
    assert [i.id for i in split] == [i.id for i in tree_queue if i.split == "valid_seen"]
    assert list(iter_alfred(TEST_FILE))[0].split == "tests_seen"


def test_annotations_jsonl_gives_the_same_queue_as_the_tree(tree_queue):
    from_jsonl = list(iter_alfred(JSONL))
    assert sorted(i.id for i in from_jsonl) == sorted(i.id for i in tree_queue)
    tree = by_id(tree_queue)
    for ins in from_jsonl:
        other = tree[ins.id]
        assert ins.tokens == other.tokens and ins.split == other.split
        assert ins.provenance.file == "annotations.jsonl" and ins.provenance.row >= 1
        assert {k: v for k, v in ins.provenance.extra.items()} == other.provenance.extra


def test_ids_are_stable_across_runs(tree_queue):
    assert [i.id for i in iter_alfred(TREE)] == [i.id for i in tree_queue]


def test_selection_by_split_task_type_and_field():
    only = list(iter_alfred(TREE, Selection(splits=frozenset({"valid_unseen"}))))
    assert {i.split for i in only} == {"valid_unseen"} and len(only) == 5
    heat = list(iter_alfred(TREE, Selection(task_types=frozenset({"pick_heat_then_place_in_recep"}))))
    assert {i.provenance.extra["task_type"] for i in heat} == {"pick_heat_then_place_in_recep"}
    tests = list(iter_alfred(TREE, Selection(task_types=frozenset({"none"}))))
    assert {i.split for i in tests} == {"tests_seen"}
    goals = list(iter_alfred(TREE, Selection(fields=frozenset({"task_desc"}))))
    assert len(goals) == 6 and {i.provenance.extra["field"] for i in goals} == {"task_desc"}


def test_unknown_split_or_task_type_is_refused_with_what_is_there():
    with pytest.raises(InputError, match="task type pick_and_place") as e:
        list(iter_alfred(TREE, Selection(task_types=frozenset({"pick_and_place"}))))
    assert "pick_and_place_simple" in e.value.fix
    with pytest.raises(InputError, match="split train"):
        list(iter_alfred(TREE, Selection(splits=frozenset({"train"}))))


def test_sample_is_balanced_and_seeded():
    sel = Selection(sample=9, seed=3)
    a = list(iter_alfred(TREE, sel))
    assert len(a) == 9
    per_type = Counter(i.provenance.extra["task_type"] or "none" for i in a)
    assert per_type == {"none": 3, "pick_and_place_simple": 3, "pick_heat_then_place_in_recep": 3}
    assert [i.id for i in iter_alfred(TREE, sel)] == [i.id for i in a]
    others = {tuple(i.id for i in iter_alfred(TREE, Selection(sample=9, seed=s))) for s in range(6)}
    assert len(others) > 1  # the seed matters
    everything = list(iter_alfred(TREE, Selection(sample=1000)))
    assert len(everything) == 28


@given(st.dictionaries(st.sampled_from("abcdefgh"), st.integers(0, 50), min_size=1), st.integers(0, 400))
def test_balanced_quotas(sizes, n):
    q = balanced_quotas(sizes, n)
    assert sum(q.values()) == min(n, sum(sizes.values()))
    assert all(0 <= q[g] <= sizes[g] for g in sizes)
    # a group that did not run out never gets more than one item fewer than any other group
    for g in sizes:
        if q[g] < sizes[g]:
            assert all(q[g] >= q[h] - 1 for h in sizes)


def test_output_is_a_valid_corpus(tmp_path):
    out = tmp_path / "queue"
    report = import_alfred(TREE, out)
    assert report.written == 28 and report.trials == 4 and report.annotations == 6 and report.sentences == 29
    assert report.folded == 1
    errors = [f for f in validate_paths([out]) if f.severity == "error"]
    assert errors == []
    m = read_manifest(out)
    assert m.name == "alfred" and {f.split for f in m.files} == {"valid_seen", "valid_unseen", "tests_seen"}
    assert len(read_instructions(out)) == 28


def test_cli_import(tage, tmp_path):
    out = tmp_path / "q"
    r = tage("import", "alfred", TREE, "-o", out, "--sample", "6", "--seed", "1", "--field", "high_descs",
             "--normalise", "punct")
    assert r.code == 0, r.err
    queue = read_instructions(out)
    assert len(queue) == 6 and {i.provenance.extra["field"] for i in queue} == {"high_descs"}
    assert "wrote 6 instructions" in r.err
    assert tage("validate", out).code == 0


# --- bad input ----------------------------------------------------------------------------------------------

def _copy_tree(tmp_path) -> Path:
    dst = tmp_path / "json_2.1.0"
    shutil.copytree(TREE, dst)
    return dst


def test_broken_json_names_file_and_line_and_leaves_output_alone(tage, tmp_path):
    tree = _copy_tree(tmp_path)
    bad = tree / "valid_seen" / "pick_and_place_simple-Cup-None-Shelf-7" / CUP_TRIAL / "traj_data.json"
    bad.write_text('{\n "turk_annotations": {\n  "anns": [\n')
    out = tmp_path / "q"
    import_alfred(TREE, out)
    before = (out / "valid_seen.jsonl").read_bytes()
    with pytest.raises(InputError) as e:
        import_alfred(tree, out)
    assert e.value.file == str(bad) and e.value.line == 4
    assert (out / "valid_seen.jsonl").read_bytes() == before
    r = tage("import", "alfred", tree, "-o", out)
    assert r.code == 2 and "invalid JSON" in r.err and "traj_data.json:4" in r.err.replace("\n", "")


def test_not_a_traj_file(tmp_path):
    f = tmp_path / "traj_data.json"
    f.write_text(json.dumps({"task_id": "x"}))
    with pytest.raises(InputError, match="no turk_annotations"):
        list(iter_trials(f))


def test_malformed_annotation_is_named(tmp_path):
    f = tmp_path / "traj_data.json"
    f.write_text(json.dumps({"task_id": "x", "turk_annotations": {"anns": [
        {"task_desc": "ok", "high_descs": []}, {"task_desc": "ok", "high_descs": "walk"}]}}))
    with pytest.raises(InputError, match=r"anns\[1\].high_descs"):
        list(iter_trials(f))


def test_bad_jsonl_line_is_named(tmp_path):
    f = tmp_path / "annotations.jsonl"
    lines = JSONL.read_text().splitlines()
    lines.insert(2, '{"split": "train", "anns": []}')
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match="'trial' is missing") as e:
        list(iter_alfred(f))
    assert e.value.line == 3
    f.write_text(lines[0] + "\n{not json\n")
    with pytest.raises(InputError, match="invalid JSON") as e:
        list(iter_alfred(f))
    assert e.value.line == 2


def test_a_trial_seen_twice_is_refused(tmp_path):
    tree = _copy_tree(tmp_path)
    shutil.copytree(tree / "valid_seen" / "pick_and_place_simple-Cup-None-Shelf-7",
                    tree / "valid_seen" / "pick_and_place_simple-Cup-None-Shelf-8")
    with pytest.raises(InputError, match="appears twice"):
        list(iter_alfred(tree))


def test_empty_folder_and_ambiguous_folder(tmp_path):
    with pytest.raises(InputError, match="no traj_data.json"):
        list(iter_alfred(tmp_path))
    tree = _copy_tree(tmp_path)
    shutil.copy(JSONL, tmp_path / "annotations.jsonl")
    with pytest.raises(InputError, match="both annotations.jsonl"):
        list(iter_alfred(tmp_path))
    assert list(iter_alfred(tree))


def test_bad_options(tage, tmp_path):
    with pytest.raises(InputError, match="normalisation"):
        list(iter_alfred(TREE, mode="lower"))
    with pytest.raises(InputError, match="unknown field"):
        list(iter_alfred(TREE, Selection(fields=frozenset({"goal"}))))
    r = tage("import", "alfred", TREE, "-o", tmp_path / "q", "--sample", "0")
    assert r.code == 2 and "at least 1" in r.err


# --- the real corpus (skipped without ../shared) ------------------------------------------------------------

@pytest.fixture(scope="module")
def shared_alfred():
    if not (SHARED_ALFRED / "annotations.jsonl").exists():
        pytest.skip("../shared/corpora/alfred is absent")
    return SHARED_ALFRED


@pytest.mark.shared
def test_real_traj_files_agree_with_the_jsonl_extract(shared_alfred, tmp_path):
    tree = list(iter_alfred(shared_alfred / "json_2.1.0", fold=False))
    trials = {i.provenance.original_id for i in tree}
    assert len(trials) == 40
    subset = tmp_path / "subset.jsonl"
    with open(shared_alfred / "annotations.jsonl") as f, open(subset, "w") as out:
        out.writelines(line for line in f if json.loads(line)["trial"] in trials)
    from_jsonl = by_id(iter_alfred(subset, fold=False))
    assert set(from_jsonl) == {i.id for i in tree}
    assert all(from_jsonl[i.id].tokens == i.tokens for i in tree)
    errors = [f for f in validate_paths([_written(tree, tmp_path)]) if f.severity == "error"]
    assert errors == []


def _written(instructions, tmp_path):
    from tage_data.corpus import write_corpus

    write_corpus(tmp_path / "real", instructions, name="alfred")
    return tmp_path / "real"


@pytest.mark.shared
@pytest.mark.slow
def test_whole_annotations_jsonl(shared_alfred, tmp_path):
    report = import_alfred(shared_alfred / "annotations.jsonl", tmp_path / "all")
    assert (report.trials, report.annotations, report.sentences) == (8051, 25728, 198431)
    assert report.written == report.distinct and report.empty == 0
    assert [f for f in validate_paths([tmp_path / "all"]) if f.severity == "error"] == []


@pytest.mark.shared
def test_balanced_sample_of_300_from_the_real_corpus(shared_alfred, tmp_path):
    report = import_alfred(shared_alfred / "annotations.jsonl", tmp_path / "q",
                           Selection(splits=frozenset({"train"}), sample=300, seed=0))
    assert report.written == 300
    # train has the 7 task types and no 'none' group: 300 = 6 x 43 + 42
    assert sorted(report.by_task_type.values()) == [42, 43, 43, 43, 43, 43, 43]


# --- the chunk cache gives spaCy's own tokens ---------------------------------------------------------------

@pytest.fixture(scope="module")
def spacy_tokenizer():
    from tage_data.converters.alfred import english_tokenizer

    return english_tokenizer()


CHUNK = st.text(alphabet="abcXYZ019.,;:!?'\"()-/$%&@#*", min_size=1, max_size=10)


@given(st.lists(st.lists(CHUNK, min_size=1, max_size=8).map(" ".join), min_size=1, max_size=5))
def test_chunk_cache_matches_whole_sentence_tokenization(spacy_tokenizer, texts):
    from tage_data.converters.alfred import ChunkCachedTokenizer, tokens_of

    cached = ChunkCachedTokenizer(spacy_tokenizer, max_entries=3)
    assert cached.by_chunk
    assert cached.tokenize_many(texts) == [tokens_of(spacy_tokenizer(t)) for t in texts]
    assert cached.tokenize_many(texts) == [tokens_of(spacy_tokenizer(t)) for t in texts]  # from the cache


# --- any crowd text makes valid instructions ------------------------------------------------------------------

CROWD = st.text(st.characters(blacklist_categories=("Cs",)), max_size=40) | st.lists(
    st.sampled_from(["Walk", "to", "the", "sink.", "  ", "\t", "\u00a0", "\u2028", "!", "...", "Pick", "up", "mug,"]),
    max_size=8).map("".join)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.lists(st.tuples(CROWD, st.lists(CROWD, max_size=4)), min_size=1, max_size=3), min_size=1, max_size=4),
       st.sampled_from(["none", "space", "punct"]), st.booleans())
def test_any_crowd_text_gives_valid_instructions(tmp_path_factory, trials, mode, fold):
    f = tmp_path_factory.mktemp("crowd") / "annotations.jsonl"
    with open(f, "w", encoding="utf-8") as out:
        for i, anns in enumerate(trials):
            out.write(json.dumps({"split": "train", "trial": f"trial_{i}", "task_type": f"type{i % 2}",
                                  "anns": [{"task_desc": d, "high_descs": h} for d, h in anns]}) + "\n")
    report_ = ImportReport()
    try:
        queue = list(iter_alfred(f, mode=mode, fold=fold, report=report_))
    except InputError as e:
        assert "no sentence matches" in e.message  # every sentence was empty
        return
    assert all(i.tokens and tuple(i.text.split()) == i.tokens for i in queue)
    assert len({i.id for i in queue}) == len(queue)
    assert sum(i.provenance.extra["count"] for i in queue) == report_.sentences - report_.empty
    assert [f for f in validate_paths([_written(queue, tmp_path_factory.mktemp("v"))]) if f.severity == "error"] == []


def test_control_characters_of_the_crowd_text_are_dropped_and_kept_raw(tmp_path):
    """An escape a browser let through is no word: `tage validate` reports it (TG604), so the queue leaves it out;
    the raw sentence keeps it."""
    f = tmp_path / "annotations.jsonl"
    raw = "Walk\x1b to the\x07 sink.\x00"
    f.write_text(json.dumps({"split": "train", "trial": "t", "anns": [{"task_desc": raw, "high_descs": ["\x1b"]}]})
                 + "\n", encoding="utf-8")
    (ins,) = iter_alfred(f)
    assert ins.tokens == ("Walk", "to", "the", "sink", ".") and ins.provenance.extra["raw"] == raw
    assert [x for x in validate_paths([_written([ins], tmp_path)]) if x.severity == "error"] == []

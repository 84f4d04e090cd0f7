"""The annotator's model without a screen: edits, the lazy store, the journal, recovery, keys, fuzzy picking."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from tage_data.errors import InputError
from tage_data.grounding import bio_problems
from tage_data.model import Instruction, Span, Status

from _annotator_helpers import annotated, make_corpus, plain, saved
from annotator import edits
from annotator.fuzzy import rank
from annotator.journal import Journal
from annotator.keys import ACTIONS, default_keys, load_keymap
from annotator.state import AnnotatorState, Filter
from annotator.store import CorpusStore, journal_path


def open_state(corpus: Path, **kw) -> AnnotatorState:
    return AnnotatorState.open(corpus, annotator="tester", **kw)


# --- edits ------------------------------------------------------------------------------------------------

def test_tasks_stay_in_sentence_order_and_elements_walk_the_tree():
    ins = plain(0, "go to the door and open it")
    ins, p = edits.add_task(ins, Span(start=5, end=5), "Opening")
    ins, p0 = edits.add_task(ins, Span(start=0, end=0), "Motion")
    assert (p, p0) == ((0,), (0,)) and [t.type for t in ins.tasks] == ["Motion", "Opening"]
    ins, pa = edits.add_argument(ins, 1, Span(start=3, end=3), "Container_portal")
    ins, pm = edits.add_modifier(ins, 1, 0, Span(start=2, end=2), "Relation")
    assert pa == (1, 0) and pm == (1, 0, 0)
    assert edits.elements(ins) == [(0,), (1,), (1, 0), (1, 0, 0)]
    ins2, tj = edits.move_task(ins, 1, -1)
    assert tj == 0 and [t.type for t in ins2.tasks] == ["Opening", "Motion"]
    assert edits.move_task(ins2, 0, -1) == (ins2, 0)
    assert edits.delete(ins, (1, 0, 0)).tasks[1].arguments[0].modifiers == ()
    assert edits.delete(ins, (1,)).tasks == ins.tasks[:1]


tags = st.lists(st.sampled_from(["O", "B-cup", "I-cup", "B-table", "I-table"]), min_size=1, max_size=8)


@settings(max_examples=200, deadline=None)
@given(tags, st.data())
def test_grounding_keeps_bio_valid(layer, data):
    """Whatever layer an edit starts from, the chunk it writes is exactly the span, and it breaks no other
    chunk into an invalid I- tag."""
    from tage_data.model import GroundingLayer

    n = len(layer)
    start = data.draw(st.integers(0, n - 1))
    end = data.draw(st.integers(start, n - 1))
    ins = Instruction(id="x", text=" ".join(["w"] * n), tokens=("w",) * n,
                      grounding=(GroundingLayer(vocabulary="tage-release@1", tags=tuple(layer)),))
    before_problems = {p.index for p in bio_problems(layer)}
    new = edits.ground(ins, "tage-release@1", Span(start=start, end=end), "bed")
    out = new.layer("tage-release@1").tags
    assert out[start] == "B-bed" and all(t == "I-bed" for t in out[start + 1:end + 1])
    assert all(out[i] == layer[i] for i in range(start))
    # problems after the edit: none inside or right after the span; elsewhere only those that were there
    after = {p.index for p in bio_problems(out)}
    assert after <= {i for i in before_problems if i < start or i > end + 1}
    back = edits.unground(new, "tage-release@1", start)
    assert all(t == "O" for t in back.layer("tage-release@1").tags[start:end + 1])


# --- the store --------------------------------------------------------------------------------------------

def test_store_reads_lazily_and_scans_statuses(tmp_path):
    corpus = make_corpus(tmp_path / "c", [annotated()])
    store = CorpusStore.open(corpus)
    assert len(store) == 6 and store._cache == {}  # nothing parsed yet
    assert [store.status(i) for i in range(6)] == [Status.todo] * 5 + [Status.done]
    assert store.get(5).id == "toy/009" and set(store._cache) == {5}
    assert store.where(5).endswith("train.jsonl:6")


def test_store_status_scan_ignores_status_keys_in_nested_data(tmp_path):
    from tage_data.corpus import write_corpus
    from tage_data.model import Provenance

    weird = plain(1, "say status done").model_copy(update={
        "provenance": Provenance(corpus="x", extra={"status": "done"}), "notes": ('"status":"done"',)})
    write_corpus(tmp_path / "c", [weird, annotated()], name="toy")
    store = CorpusStore.open(tmp_path / "c")
    assert [store.status(0), store.status(1)] == [Status.todo, Status.done]


def test_save_keeps_layout_manifest_fields_and_extra_files(tmp_path):
    from tage_data.corpus import read_manifest, write_corpus

    items = [plain(0, "open the door"), plain(1, "close the window").model_copy(update={"split": "dev"})]
    write_corpus(tmp_path / "c", items, name="toy", description="invented", license="MIT")
    (tmp_path / "c" / "repairs.jsonl").write_text('{"id": "toy/000"}\n')
    state = open_state(tmp_path / "c")
    state.open_instruction(1)
    state.add_task("Opening")
    state.save()
    m = read_manifest(tmp_path / "c")
    assert (m.name, m.description, m.license) == ("toy", "invented", "MIT")
    # the untouched file keeps its name; the edited one becomes a shard of its split (and the old file goes)
    assert [(f.split, f.instructions) for f in m.files] == [("train", 1), ("dev", 1)]
    assert m.files[0].path == "train.jsonl" and re.fullmatch(r"dev/0000000-[0-9a-f]{12}\.jsonl", m.files[1].path)
    assert not (tmp_path / "c" / "dev.jsonl").exists()
    assert (tmp_path / "c" / "repairs.jsonl").read_text() == '{"id": "toy/000"}\n'
    assert saved(tmp_path / "c")["toy/001"].tasks[0].type == "Opening"


def test_single_jsonl_file_is_saved_in_place(tmp_path):
    from tage_data.corpus import read_instructions, write_jsonl

    path = tmp_path / "queue.jsonl"
    write_jsonl(path, [plain(0, "turn left")])
    state = open_state(path)
    state.open_instruction(0)
    state.add_task("Rotation")
    state.save()
    assert read_instructions(path)[0].tasks[0].type == "Rotation"
    # everything is saved: the journal is set aside as .prev, the next edit starts a new one
    assert not journal_path(path).exists() and journal_path(path).with_name("queue.jsonl.journal.prev").exists()


def test_bad_input_is_a_clear_error(tmp_path):
    with pytest.raises(InputError, match="no such corpus"):
        CorpusStore.open(tmp_path / "missing")
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "train.csv").write_text("input,tage_output,seq2seq_output\n")
    with pytest.raises(InputError, match="--save-to"):
        CorpusStore.open(tmp_path / "c")
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"id": "a", "text": "x", "tokens": ["x"]}\n{"id": ""}\n')
    store = CorpusStore.open(bad)
    with pytest.raises(InputError) as e:
        store.get(1)
    assert e.value.line == 2 and "bad.jsonl" in e.value.file


# --- filters ----------------------------------------------------------------------------------------------

def test_filter_parsing_and_matching(tmp_path):
    state = open_state(make_corpus(tmp_path / "c", [annotated()]))
    f = Filter.parse("status:todo,done type:Placing problem:TG3 the cup")
    assert f.status == {Status.todo, Status.done} and f.task_type == "Placing" and f.problem == "TG3" and f.text == "the cup"
    with pytest.raises(InputError):
        Filter.parse("status:finished")
    ids = lambda flt: [state.store.get(i).id for i in state.compute_view(Filter.parse(flt))]
    assert ids("status:done") == ["toy/009"]
    assert ids("lamp") == ["toy/002"]
    assert ids("type:picking") == ["toy/009"]
    assert ids("problem:any") == []
    state.open_instruction(0)
    state.add_task("Placing")
    assert ids("problem:TG301") == ["toy/000"] and ids("problem:warning") == ["toy/000"]
    assert ids("status:in_progress") == ["toy/000"]


# --- journal, replay and recovery -------------------------------------------------------------------------

def test_every_edit_is_journaled_before_it_is_visible(tmp_path):
    corpus = make_corpus(tmp_path / "c")
    state = open_state(corpus)
    seen = []
    j = journal_path(corpus)
    state.subscribe(lambda what: seen.append(len(j.read_bytes().splitlines()) if j.exists() else 0))
    state.open_instruction(0)
    state.add_task("Placing")
    # the listener ran after the journal already held header + 1 entry
    assert seen[-1] == 2
    entry = json.loads(journal_path(corpus).read_bytes().splitlines()[1])
    assert entry["index"] == 0 and entry["instruction"]["tasks"][0]["type"] == "Placing"
    assert entry["instruction"]["annotator"] == "tester" and entry["instruction"]["status"] == "in_progress"


def test_replay_on_start_then_save_rotates(tmp_path):
    corpus = make_corpus(tmp_path / "c")
    s1 = open_state(corpus)
    s1.open_instruction(2)
    s1.add_task("Changing_operational_state")
    s1.close()  # as if killed: never saved
    s2 = open_state(corpus)
    assert "recovered 1 unsaved change " in s2.message
    assert s2.store.get(2).tasks[0].type == "Changing_operational_state"
    s2.save()
    assert saved(corpus)["toy/002"].tasks[0].type == "Changing_operational_state"
    assert not journal_path(corpus).exists()  # every change is saved: no journal until the next edit
    s2.close()
    s3 = open_state(corpus)
    assert s3.message == "" and not s3.store.dirty


def test_torn_last_line_is_the_keystroke_in_flight(tmp_path):
    corpus = make_corpus(tmp_path / "c")
    s1 = open_state(corpus)
    s1.open_instruction(0)
    s1.add_task("Placing")
    s1.add_task("Motion")
    s1.close()
    j = journal_path(corpus)
    data = j.read_bytes()
    j.write_bytes(data[: len(data) - 25])  # cut the last entry short
    s2 = open_state(corpus)
    assert [t.type for t in s2.store.get(0).tasks] == ["Placing"]
    s2.open_instruction(1)
    s2.add_task("Motion")  # appending after a torn tail starts on a fresh line
    s2.close()
    s3 = open_state(corpus)
    assert [t.type for t in s3.store.get(1).tasks] == ["Motion"] and [t.type for t in s3.store.get(0).tasks] == ["Placing"]


def test_journal_of_an_older_corpus_is_set_aside_not_replayed(tmp_path):
    corpus = make_corpus(tmp_path / "c")
    s1 = open_state(corpus)
    s1.open_instruction(0)
    s1.add_task("Placing")
    s1.close()
    make_corpus(corpus, [annotated()])  # someone rewrote the corpus meanwhile
    s2 = open_state(corpus)
    assert "set aside" in s2.message and saved(corpus)["toy/000"].tasks == ()
    assert s2.store.get(0).tasks == () and list(tmp_path.glob("c.journal.stale-*"))


def test_kill_between_save_and_rotation_replays_nothing_stale(tmp_path, monkeypatch):
    corpus = make_corpus(tmp_path / "c")
    s1 = open_state(corpus)
    s1.open_instruction(0)
    s1.add_task("Placing")
    monkeypatch.setattr(Journal, "rotate", lambda *a: (_ for _ in ()).throw(KeyboardInterrupt()))
    with pytest.raises(KeyboardInterrupt):
        s1.save()  # the corpus is written, the journal not yet rotated
    monkeypatch.undo()
    s1.close()
    s2 = open_state(corpus)
    assert [t.type for t in s2.store.get(0).tasks] == ["Placing"] and not s2.store.dirty


def test_interrupted_folder_swap_is_rolled_back(tmp_path):
    corpus = make_corpus(tmp_path / "c")
    os.replace(corpus, tmp_path / ".c.old")  # killed between the two renames of atomic_directory
    state = open_state(corpus)
    assert "interrupted save" in state.message and len(state.store) == 5


def test_journal_for_another_corpus_is_refused(tmp_path):
    corpus = make_corpus(tmp_path / "c")
    s1 = open_state(corpus)
    s1.open_instruction(4)
    s1.add_task("Searching")
    s1.close()
    # same fingerprint cannot be faked easily; simulate a journal whose entry names another instruction
    j = journal_path(corpus)
    lines = j.read_bytes().splitlines()
    entry = json.loads(lines[1])
    entry["index"] = 0
    j.write_bytes(lines[0] + b"\n" + json.dumps(entry).encode() + b"\n")
    with pytest.raises(InputError, match="not instruction 1"):
        open_state(corpus)


def test_undo_redo_history_spans_instructions_and_is_journaled(tmp_path):
    corpus = make_corpus(tmp_path / "c")
    s = open_state(corpus)
    s.open_instruction(0)
    s.add_task("Placing")
    s.open_instruction(3)
    s.add_task("Picking")
    assert s.undo() and s.current == 3 and s.store.get(3).tasks == ()
    assert s.undo() and s.current == 0 and s.store.get(0) == s.store.original(0)
    assert not s.undo()
    assert s.redo() and s.store.get(0).tasks[0].type == "Placing"
    s.close()
    s2 = open_state(corpus)  # the journal replays to the state after the redo
    assert s2.store.get(0).tasks[0].type == "Placing" and s2.store.get(3).tasks == ()


def test_progress_counts_done_since_opening(tmp_path):
    t = [0.0]
    state = AnnotatorState.open(make_corpus(tmp_path / "c", [annotated()]), annotator="x", clock=lambda: t[0])
    state.open_instruction(0)
    state.add_task("Placing")
    state.mark_done()
    t[0] = 1800.0
    assert state.progress() == (2, 6, 1, 2.0)


# --- keys and pickers -------------------------------------------------------------------------------------

def test_default_keys_are_the_issues():
    k = default_keys()
    expected = {"queue.down": "j,down", "queue.up": "k,up", "queue.open": "enter", "instruction.left": "left",
                "instruction.right": "right", "instruction.extend_left": "shift+left",
                "instruction.extend_right": "shift+right", "instruction.task": "t", "instruction.argument": "a",
                "instruction.modifier": "m", "instruction.ground": "g", "instruction.delete": "x",
                "instruction.done": "d", "instruction.next": "n", "instruction.previous": "p", "app.undo": "u",
                "app.redo": "ctrl+r", "queue.search": "slash", "app.help": "question_mark", "app.save": "ctrl+s",
                "app.quit": "q"}
    assert {key: k[key] for key in expected} == expected
    assert len({a.id for a in ACTIONS}) == len(ACTIONS)


def test_key_file_toml_json_and_errors(tmp_path):
    (tmp_path / "k.toml").write_text('"instruction.task" = "T"\n')
    (tmp_path / "k.json").write_text('{"app.quit": "Q"}')
    assert load_keymap(tmp_path / "k.toml") == {"instruction.task": "T"}
    assert load_keymap(tmp_path / "k.json") == {"app.quit": "Q"}
    (tmp_path / "bad.toml").write_text('"instruction.nope" = "T"\n')
    with pytest.raises(InputError, match="unknown binding id"):
        load_keymap(tmp_path / "bad.toml")
    (tmp_path / "broken.toml").write_text('instruction.task = \n')
    with pytest.raises(InputError, match="not valid TOML"):
        load_keymap(tmp_path / "broken.toml")


def test_fuzzy_ranking_prefers_prefixes_and_keeps_usual_first():
    names = ["Theme", "Goal", "Agent", "Area", "Operational_state", "Container_portal"]
    assert rank("", names) == names
    assert rank("go", names)[0] == "Goal"
    assert rank("cp", names)[0] == "Container_portal"
    assert rank("opst", names) == ["Operational_state"]
    assert rank("zz", names) == []


def test_guidelines_cover_every_inventory_type():
    from annotator import guidelines
    from tage_data.inventory import load_inventory

    inv = load_inventory()
    missing = [n for n in (*inv.task_types, *inv.argument_types, *inv.modifier_types) if guidelines.section(n) is None]
    assert missing == []
    assert "Placing" in guidelines.section("Placing") and "Theme" in guidelines.section("Placing")


def test_one_annotator_per_corpus_at_a_time(tmp_path):
    corpus = make_corpus(tmp_path / "c")
    first = open_state(corpus)
    with pytest.raises(InputError, match="another annotator"):
        open_state(corpus)
    first.close()
    open_state(corpus).close()  # free again once the first one is closed


SHARED = Path(__file__).resolve().parents[1] / ".." / "shared"


@pytest.mark.shared
def test_opens_the_real_release_and_saves_it_canonically(tmp_path):
    release = SHARED / "corpora" / "tage-release"
    if not (release / "data" / "train.csv").exists():
        pytest.skip("the tagE release is not in ../shared")
    state = open_state(release, save_to=tmp_path / "out")
    assert len(state.store) == 1942  # train 1,180 + dev 182 + test 580
    counts = state.store.status_counts()
    assert counts[Status.done] + counts[Status.needs_review] == 1942
    state.open_instruction(0)
    first = state.instruction
    assert first.id == "tage-release/train/0001" and first.tasks
    state.mark_done()
    state.save()
    state.close()
    again = open_state(release, save_to=tmp_path / "out")  # continues from the saved folder
    assert again.store.kind == "folder" and len(again.store) == 1942
    assert again.store.get(0).annotator == "tester"


def test_a_failed_open_releases_the_lock(tmp_path):
    corpus = make_corpus(tmp_path / "c")
    journal_path(corpus).write_text("this is not a journal\n")
    with pytest.raises(InputError, match="not an annotator journal"):
        open_state(corpus)
    journal_path(corpus).unlink()
    open_state(corpus).close()

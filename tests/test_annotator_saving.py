"""Saving costs what changed, runs while the screen keeps answering, never loses an edit, and quitting
without changes writes nothing."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from tage_data.corpus import read_instructions, read_manifest, write_corpus
from tage_data.model import Instruction, Status, tokenize

pytest.importorskip("textual")  # the app and its screens are built on Textual

from _annotator_helpers import SENTENCES, annotated, files_state, make_corpus, plain, press, saved, settle, sync
from annotator import saving
from annotator.app import AnnotatorApp
from annotator.journal import Journal
from annotator.state import AnnotatorState
from annotator.store import journal_path

pytestmark = pytest.mark.extra("annotator")

SIZE = (100, 30)


def big_corpus(folder: Path, n: int = 12_000) -> Path:
    """Invented filler, about 2.5 MB: a first save cuts it into three shards."""
    items = [plain(i, t) for i, t in enumerate(SENTENCES)]
    items += [Instruction(id=f"fill/{i:06d}", text=f"move the box number {i} to shelf {i % 7} near the window",
                          tokens=tokenize(f"move the box number {i} to shelf {i % 7} near the window"), split="train")
              for i in range(n)]
    items.append(plain(99, "open the door").model_copy(update={"split": "dev"}))
    write_corpus(folder, items, name="big")
    return folder


def edit(state: AnnotatorState, index: int, task: str = "Placing") -> None:
    state.open_instruction(index)
    state.add_task(task)


# --- quitting and saving without changes write nothing -------------------------------------------------------

@sync
async def test_quit_without_changes_writes_nothing(tmp_path):
    corpus = make_corpus(tmp_path / "c", [annotated()])
    s = AnnotatorState.open(corpus, annotator="x")  # an earlier session that saved, so a .prev journal exists too
    edit(s, 0)
    s.save()
    s.close()
    before = files_state(tmp_path)
    time.sleep(0.01)  # a rewrite would show in the mtimes
    app = AnnotatorApp(AnnotatorState.open(corpus, annotator="x"))
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "j", "k", "enter", "right", "down", "escape", "ctrl+s")
        assert "nothing to save" in app.state.message
        await press(pilot, "q")
    assert files_state(tmp_path) == before


# --- what a save costs -----------------------------------------------------------------------------------------

def test_a_save_rewrites_only_the_shard_an_edit_is_in(tmp_path):
    corpus = big_corpus(tmp_path / "c")
    s = AnnotatorState.open(corpus, annotator="x")
    edit(s, 3)
    s.save()  # the first save cuts the edited file into shards of about 1 MB
    m = read_manifest(corpus)
    assert [f.split for f in m.files] == ["train", "train", "train", "dev"] and m.files[-1].path == "dev.jsonl"
    assert all(f.path.startswith("train/") for f in m.files[:3]) and not (corpus / "train.jsonl").exists()
    before = files_state(corpus)
    time.sleep(0.01)
    edit(s, 12_000)  # in the last train shard
    s.save()
    after = files_state(corpus)
    changed = {k for k in before.keys() | after.keys() if before.get(k) != after.get(k)}
    old_shard = read_manifest(corpus).files[2].path
    assert len(changed) == 3 and "manifest.json" in changed and old_shard in changed  # old shard gone, new one in
    assert s.last_save.files_written == 2 and s.last_save.bytes_written < 1_500_000
    s.close()
    # what the foundation reads is the annotated corpus, in its order, and validates without a TG705
    got = read_instructions(corpus)
    assert len(got) == 12_006 and got[3].tasks[0].type == "Placing" and got[12_000].tasks[0].type == "Placing"
    from tage_data.validator import validate_paths

    assert not [f for f in validate_paths([corpus]) if f.code in ("TG705", "TG709")]  # shards are members


def test_undoing_every_edit_of_a_file_leaves_it_alone(tmp_path):
    corpus = make_corpus(tmp_path / "c")
    s = AnnotatorState.open(corpus, annotator="x")
    edit(s, 1)
    s.undo()
    before = files_state(corpus)
    s.save()
    assert files_state(corpus) == before and not s.store.dirty
    s.close()


# --- nothing is lost, whenever the process dies ---------------------------------------------------------------

def test_edits_made_while_a_save_runs_survive_a_kill_after_its_commit(tmp_path, monkeypatch):
    corpus = make_corpus(tmp_path / "c")
    s = AnnotatorState.open(corpus, annotator="x")
    edit(s, 0)
    job = s.begin_save()
    edit(s, 2, "Motion")  # while the save runs (it covers only the first edit)
    monkeypatch.setattr(Journal, "rotate", lambda *a: (_ for _ in ()).throw(KeyboardInterrupt()))
    with pytest.raises(KeyboardInterrupt):
        job.run()  # killed after the new manifest is in, before the journal rotated
    monkeypatch.undo()
    s.close()
    assert saved(corpus)["toy/000"].tasks[0].type == "Placing" and saved(corpus)["toy/002"].tasks == ()
    again = AnnotatorState.open(corpus, annotator="x")
    assert [t.type for t in again.store.get(2).tasks] == ["Motion"] and again.store.dirty
    assert "recovered 1 unsaved change " in again.message
    again.save()
    again.close()
    assert saved(corpus)["toy/002"].tasks[0].type == "Motion"


def test_a_save_killed_before_its_commit_leaves_the_old_corpus_and_no_leftovers(tmp_path, monkeypatch):
    corpus = big_corpus(tmp_path / "c", n=6000)
    pristine = files_state(corpus)
    s = AnnotatorState.open(corpus, annotator="x")
    edit(s, 1)
    monkeypatch.setattr(saving, "_commit_manifest", lambda *a: (_ for _ in ()).throw(KeyboardInterrupt()))
    with pytest.raises(KeyboardInterrupt):
        s.save()  # shards written, manifest not yet renamed in
    monkeypatch.undo()
    s.close()
    assert list((corpus / "train").iterdir())  # the orphan shards of the killed save
    again = AnnotatorState.open(corpus, annotator="x")
    assert "removed 2 files an interrupted save left behind" in again.message and not (corpus / "train").exists()
    assert files_state(corpus) == pristine
    assert [t.type for t in again.store.get(1).tasks] == ["Placing"]  # from the journal
    again.close()


# --- the screen keeps answering --------------------------------------------------------------------------------

@sync
async def test_keys_are_answered_while_a_save_runs(tmp_path, monkeypatch):
    corpus = make_corpus(tmp_path / "c")
    release = threading.Event()
    step = saving.SaveJob._step
    monkeypatch.setattr(saving.SaveJob, "_step", lambda self: (release.wait(20), step(self)))  # a save that hangs
    app = AnnotatorApp(AnnotatorState.open(corpus, annotator="x"))
    async with app.run_test(size=SIZE) as pilot:
        st = app.state
        await press(pilot, "enter", "t", *"Placing", "enter", "escape", "ctrl+s", saves=False)
        assert st.saving is not None
        await press(pilot, "j", "j", "enter", "t", *"Motion", "enter", saves=False)  # an edit during the save
        assert st.saving is not None and st.current == 2 and st.instruction.tasks[0].type == "Motion"
        assert "saving" in str(app.screen.query_one("#progress").render())
        release.set()
        await settle(app)  # the save ends
        assert st.saving is None and list(st.store.unsaved) == [2] and "saved 1 change" in st.message
        await press(pilot, "q")  # saves the edit made during the first save
    s = saved(corpus)
    assert s["toy/000"].tasks[0].type == "Placing" and s["toy/002"].tasks[0].type == "Motion"
    assert not journal_path(corpus).exists()


def test_needs_review_with_a_note_is_valid_and_without_tasks_needs_the_note(tmp_path):
    s = AnnotatorState.open(make_corpus(tmp_path / "c"), annotator="x")
    s.open_instruction(0)
    assert not s.mark_needs_review("") and s.instruction.status is Status.todo
    assert s.mark_needs_review("is the mug the Theme?")
    assert s.instruction.status is Status.needs_review and s.instruction.notes == ("is the mug the Theme?",)
    assert s.findings(0) == []  # no TG603: the guidelines' "when unsure, say why"
    s.close()


# --- the saved corpus is always what the annotator holds ------------------------------------------------------

from hypothesis import HealthCheck, given, settings, strategies as hst  # noqa: E402


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edits=hst.lists(hst.tuples(hst.integers(0, 29), hst.sampled_from(["Placing", "Motion", "undo"])),
                       min_size=1, max_size=12),
       saves=hst.sets(hst.integers(0, 11), max_size=4), blank_lines=hst.booleans(), trailing_newline=hst.booleans())
def test_every_save_reads_back_as_the_state(tmp_path_factory, monkeypatch, edits, saves, blank_lines,
                                             trailing_newline):
    """Whatever the edits, saves in between and the file's quirks (blank lines, no final newline), the folder
    the foundation reads back is what the annotator holds, in order; shards stay small."""
    monkeypatch.setattr(saving, "SHARD_BYTES", 700)  # many shards from a small corpus
    folder = tmp_path_factory.mktemp("c") / "c"
    items = [plain(i, f"move box {i} to the shelf").model_copy(update={"split": "train" if i < 20 else "dev"})
             for i in range(30)]
    write_corpus(folder, items, name="prop")
    train = folder / "train.jsonl"
    lines = train.read_bytes().split(b"\n")[:-1]
    if blank_lines:
        lines.insert(5, b"")
        lines.insert(9, b"   ")
    train.write_bytes(b"\n".join(lines) + (b"\n" if trailing_newline else b""))
    from tage_data.corpus import sha256_file

    m = read_manifest(folder)  # keep the manifest true to the bytes, as a tool that wrote them would
    m.files[0].sha256 = sha256_file(train)
    (folder / "manifest.json").write_text(m.model_dump_json(indent=2) + "\n")
    s = AnnotatorState.open(folder, annotator="p")
    for k, (i, what) in enumerate(edits):
        if what == "undo":
            s.undo()
        else:
            edit(s, i, what)
        if k in saves:
            s.save()
    s.save()
    held = [ins.model_dump_json() for ins in s.store]
    s.close()
    assert [ins.model_dump_json() for ins in read_instructions(folder)] == held
    listed = [f.path for f in read_manifest(folder).files]
    on_disk = sorted(str(p.relative_to(folder)) for p in folder.rglob("*.jsonl"))
    assert sorted(listed) == on_disk  # nothing left behind, nothing missing
    again = AnnotatorState.open(folder, annotator="p")
    assert [ins.model_dump_json() for ins in again.store] == held and not again.store.dirty
    again.close()


def test_save_to_another_folder_then_carry_on_there(tmp_path):
    src = big_corpus(tmp_path / "src", n=100)
    (src / "repairs.jsonl").write_text('{"id": "toy/000"}\n')
    pristine = files_state(src)
    out = tmp_path / "out"
    s = AnnotatorState.open(src, save_to=out, annotator="x")
    edit(s, 0)
    s.save()
    s.close()
    assert files_state(src) == pristine  # the source is never written
    m = read_manifest(out)
    assert m.files[-1].path == "dev.jsonl" and (out / "dev.jsonl").read_bytes() == (src / "dev.jsonl").read_bytes()
    assert (out / "repairs.jsonl").exists() and saved(out)["toy/000"].tasks[0].type == "Placing"
    again = AnnotatorState.open(src, save_to=out, annotator="x")  # the same command carries on from out
    assert again.store.source == out and again.store.get(0).tasks[0].type == "Placing"
    edit(again, 105, "Opening")  # the dev instruction
    again.save()
    again.close()
    assert saved(out)["toy/099"].tasks[0].type == "Opening" and saved(out)["toy/000"].tasks[0].type == "Placing"
    other = make_corpus(tmp_path / "other")
    with pytest.raises(Exception, match="already holds a corpus of 106"):
        AnnotatorState.open(other, save_to=out, annotator="x")


def test_a_jsonl_file_saved_into_a_folder(tmp_path):
    from tage_data.corpus import write_jsonl

    path = tmp_path / "queue.jsonl"
    write_jsonl(path, [plain(i, t) for i, t in enumerate(SENTENCES)])
    s = AnnotatorState.open(path, save_to=tmp_path / "out", annotator="x")
    edit(s, 4, "Searching")
    s.save()
    edit(s, 0)
    s.save()
    s.close()
    got = saved(tmp_path / "out")
    assert got["toy/004"].tasks[0].type == "Searching" and got["toy/000"].tasks[0].type == "Placing"
    assert path.read_bytes().count(b"\n") == 5 and b"Searching" not in path.read_bytes()


def test_a_read_only_corpus_folder_is_saved_by_a_swap_and_stays_read_only(tmp_path):
    from test_output_guard import unprivileged  # file modes apply, also when the tests run as root

    corpus = make_corpus(tmp_path / "c", [annotated()])
    s = AnnotatorState.open(corpus, annotator="x")
    edit(s, 0)
    s.save()  # in place: the edited file becomes a shard
    corpus.chmod(0o555)
    inode = corpus.stat().st_ino
    try:
        with unprivileged():
            edit(s, 2, "Motion")
            s.save()  # cannot write into the folder: rebuilt beside it and swapped in
            assert corpus.stat().st_ino != inode
            edit(s, 4, "Searching")
            s.save()
            assert corpus.stat().st_mode & 0o777 == 0o555
            assert sorted(p.name for p in tmp_path.iterdir()) == ["c", "c.journal.prev", "c.lock"]
    finally:
        corpus.chmod(0o755)
    s.close()
    got = saved(corpus)
    assert [got[k].tasks[0].type for k in ("toy/000", "toy/002", "toy/004")] == ["Placing", "Motion", "Searching"]


@sync
async def test_a_covered_screen_draws_nothing_and_catches_up_when_uncovered(tmp_path):
    """The queue under the instruction screen used to redraw its message line on ctrl+s; Textual forwards a
    covered screen's repaints to the top one, so each ctrl+s repainted the whole terminal, twice, in the frame
    of the next key (the p95 'key while a save runs' of benchmarks/bench_annotator.py)."""
    from annotator.widgets.progress import MessageLine
    from annotator.widgets.queue_list import QueueList

    corpus = make_corpus(tmp_path / "corpus")
    app = AnnotatorApp(AnnotatorState.open(corpus, annotator="ann1"))
    async with app.run_test(size=SIZE) as pilot:
        queue = app.screen
        message, rows = queue.query_one("#message", MessageLine), queue.query_one(QueueList)
        assert "·" in rows.render_line(0).text  # toy/000 is to do
        await press(pilot, "enter", "ctrl+s")  # nothing to save yet: the instruction screen says so
        assert "nothing to save" in app.screen.query_one("#message", MessageLine).render().plain
        covered = message.render().plain
        await press(pilot, "shift+right", "t")
        await press(pilot, *"Picking", "enter")
        await press(pilot, "d")  # done: the queue's first row changes
        assert message.render().plain == covered  # the covered queue drew nothing
        await press(pilot, "escape")
        assert app.screen is queue
        assert message.render().plain.strip() == app.state.message.strip()  # caught up on resume
        assert "✔" in rows.render_line(0).text

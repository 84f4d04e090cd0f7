"""Every workflow of `tage annotate`, driven through Textual's pilot; assertions are on the SAVED corpus."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tage_data.model import Span, Status

pytest.importorskip("textual")  # the app and its screens are built on Textual

from _annotator_helpers import annotated, make_corpus, press, saved, sync
from annotator.app import AnnotatorApp
from annotator.screens.confirm import ConfirmScreen
from annotator.screens.help import HelpScreen
from annotator.screens.instruction import InstructionScreen
from annotator.screens.picker import PickerScreen
from annotator.state import AnnotatorState

pytestmark = pytest.mark.extra("annotator")

SIZE = (110, 32)


def keys_for(text: str) -> list[str]:
    return list(text)


async def pick(pilot, name: str) -> None:
    """Type a picker's filter and choose."""
    assert isinstance(pilot.app.screen, PickerScreen), pilot.app.screen
    await press(pilot, *keys_for(name), "enter")


@pytest.fixture
def corpus(tmp_path: Path) -> Path:
    return make_corpus(tmp_path / "corpus", [annotated()])


def app_for(corpus: Path, **kw) -> AnnotatorApp:
    return AnnotatorApp(AnnotatorState.open(corpus, annotator="ann1"), **kw)


@sync
async def test_annotate_one_instruction_end_to_end(corpus):
    app = app_for(corpus)
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "enter")  # open "put the red mug on the shelf"
        assert isinstance(app.screen, InstructionScreen)
        await press(pilot, "t")
        await pick(pilot, "Placing")
        await press(pilot, "right", "right", "shift+right", "a")  # "red mug"
        await pick(pilot, "Theme")
        await press(pilot, "m")  # modifier on the current argument: "red"
        await pick(pilot, "isColour")
        await press(pilot, "shift+left")  # the selection is the argument's span minus "mug": fix it below
        await press(pilot, "right", "right", "right", "right", "a")  # "shelf"
        await pick(pilot, "Goal")
        await press(pilot, "g")
        await pick(pilot, "shelf")
        await press(pilot, "d", "q")
    ins = saved(corpus)["toy/000"]
    t = ins.tasks[0]
    assert (t.type, t.span) == ("Placing", Span(start=0, end=0))
    assert [(a.type, a.span.start, a.span.end) for a in t.arguments] == [("Theme", 2, 3), ("Goal", 6, 6)]
    assert [(m.type, m.span.start, m.span.end) for m in t.arguments[0].modifiers] == [("isColour", 3, 3)]
    assert ins.layer("tage-release").tags[6] == "B-shelf"
    assert ins.status is Status.done and ins.annotator == "ann1" and ins.updated_at is not None


@sync
async def test_sharing_second_type_and_coreference_by_reuse(corpus):
    app = app_for(corpus)
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "j", "j", "j", "enter")  # "pick up the book and bring it to me"
        await press(pilot, "shift+right", "t")
        await pick(pilot, "Picking")
        await press(pilot, "right", "right", "a")  # "book"
        await pick(pilot, "Theme")
        await press(pilot, "right", "right", "t")  # "bring"
        await pick(pilot, "Bringing")
        # "it" is annotated by pointing at its antecedent: reuse the span of "book"
        await press(pilot, "r")
        await pick(pilot, "3-3")
        await pick(pilot, "Theme")
        # one span with a second type in the same task
        await press(pilot, "r")
        await pick(pilot, "3-3")
        await pick(pilot, "Source")
        await press(pilot, "ctrl+s")
        await pilot.pause()
    ins = saved(corpus)["toy/003"]
    picking, bringing = ins.tasks
    assert picking.type == "Picking" and [a.span for a in picking.arguments] == [Span(start=3, end=3)]
    assert bringing.type == "Bringing" and bringing.span == Span(start=5, end=5)
    assert [(a.type, a.span.start) for a in bringing.arguments] == [("Theme", 3), ("Source", 3)]


@sync
async def test_edit_delete_boundaries_and_reorder(tmp_path):
    corpus = make_corpus(tmp_path / "c", [annotated()])
    app = app_for(corpus)
    async with app.run_test(size=SIZE) as pilot:
        for _ in range(5):
            await press(pilot, "j")
        await press(pilot, "enter")  # "pick up the cup and place it on the table": Picking, Placing
        await press(pilot, "down", "down")  # task 1 (Picking), then its argument Theme
        await press(pilot, "e")
        await pick(pilot, "Source")  # change the argument's type
        await press(pilot, "right", "right", "shift+right", "b")  # change its boundaries to 2-3 ("the cup")
        await press(pilot, "up", "right_square_bracket")  # move Picking after Placing
        assert [t.type for t in app.state.instruction.tasks] == ["Placing", "Picking"]
        await press(pilot, "up", "x")  # the element before Picking is Placing's Goal: delete it
        await press(pilot, "q")
    ins = saved(corpus)["toy/009"]
    placing, picking = ins.tasks
    assert (placing.type, picking.type) == ("Placing", "Picking")
    assert [(a.type, a.span.start) for a in placing.arguments] == [("Theme", 3)]
    assert [(a.type, a.span.start, a.span.end) for a in picking.arguments] == [("Source", 2, 3)]


@sync
async def test_grounding_mode_bio_and_layers(tmp_path):
    from tage_data.model import GroundingLayer

    extra = annotated(9).model_copy(update={"grounding": (
        GroundingLayer(vocabulary="tage-release@1", tags=("O",) * 10),
        GroundingLayer(vocabulary="other@1", tags=("O",) * 10))})
    corpus = make_corpus(tmp_path / "c", [extra])
    app = app_for(corpus)
    async with app.run_test(size=SIZE) as pilot:
        for _ in range(5):
            await press(pilot, "j")
        await press(pilot, "enter")
        await press(pilot, "right", "right", "right", "right", "right", "right", "right", "right", "shift+right")  # 8-9
        await press(pilot, "g")
        await pick(pilot, "table")
        await press(pilot, "left", "left", "left", "left", "left", "left")  # token 3 "cup"
        await press(pilot, "g")
        await pick(pilot, "cup")
        await press(pilot, "x")  # no element chosen: removes the chunk under the cursor (cup)
        await press(pilot, "g")
        await pick(pilot, "cup")
        # with a tree element chosen, x deletes it; in grounding mode, x works on the chunk instead
        await press(pilot, "down", "right", "right", "right", "right", "right", "ctrl+g", "x")  # token 8: "the table"
        assert app.state.grounding_mode and len(app.state.instruction.tasks) == 2
        await press(pilot, "shift+right", "g")
        await pick(pilot, "table")  # and back
        await press(pilot, "ctrl+g")
        await press(pilot, "v")  # the other layer: its vocabulary is unknown, grounding says so
        assert app.state.vocabulary == "other@1"
        await press(pilot, "q")
    ins = saved(corpus)["toy/009"]
    assert ins.layer("tage-release@1").tags == ("O", "O", "O", "B-cup", "O", "O", "O", "O", "B-table", "I-table")
    assert ins.layer("other@1").tags == ("O",) * 10


@sync
async def test_live_validation_and_done_with_errors_asks(corpus):
    app = app_for(corpus)
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "enter", "d")  # done without tasks would be an error (TG603): it asks first
        assert isinstance(app.screen, ConfirmScreen)
        await press(pilot, "n")
        assert app.state.instruction.status is Status.todo
        await press(pilot, "t")
        await pick(pilot, "Placing")
        # a task with no arguments: a warning, inline in the tree and in the panel, as soon as it exists
        assert "TG301" in str(app.screen.query_one("#problems").render())
        assert "TG301" in str(app.screen.query_one("#tree").render())
        await press(pilot, "right", "right", "right", "a")
        await pick(pilot, "Theme")
        assert "no problems" in str(app.screen.query_one("#problems").render())
        await press(pilot, "a")
        await pick(pilot, "Theme")  # the same argument twice in one task: an error (TG303)
        assert "TG303" in str(app.screen.query_one("#problems").render())
        await press(pilot, "d")
        assert isinstance(app.screen, ConfirmScreen)
        await press(pilot, "y")
        await press(pilot, "n", "d")  # the next instruction has no tasks either: refuse this time
        await press(pilot, "escape")
        await press(pilot, "q")
    s = saved(corpus)
    assert s["toy/000"].status is Status.done and [a.type for a in s["toy/000"].tasks[0].arguments] == ["Theme", "Theme"]
    assert s["toy/001"].status is Status.todo


@sync
async def test_undo_redo_across_instruction_switches(corpus):
    app = app_for(corpus)
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "enter", "t")
        await pick(pilot, "Placing")
        await press(pilot, "n", "t")  # next instruction
        await pick(pilot, "Motion")
        await press(pilot, "u")  # undo the Motion task (instruction 2)
        await press(pilot, "u")  # undo the Placing task: the view follows to instruction 1
        assert app.state.current == 0
        await press(pilot, "ctrl+r")  # redo Placing
        await press(pilot, "escape")  # back to the list; redo from there reopens the instruction it changes
        await press(pilot, "ctrl+r")
        assert isinstance(app.screen, InstructionScreen) and app.state.current == 1
        await press(pilot, "q")
    s = saved(corpus)
    assert [t.type for t in s["toy/000"].tasks] == ["Placing"]
    assert [t.type for t in s["toy/001"].tasks] == ["Motion"]
    assert s["toy/002"].tasks == ()


@sync
async def test_filters_status_type_text_problem(corpus):
    app = app_for(corpus)
    async with app.run_test(size=SIZE) as pilot:
        st = app.state
        await press(pilot, "slash", *"status:done", "enter")
        assert [st.store.get(i).id for i in st.view] == ["toy/009"]
        await press(pilot, "slash", "ctrl+u", *"type:placing", "enter")
        assert [st.store.get(i).id for i in st.view] == ["toy/009"]
        await press(pilot, "slash", "ctrl+u", *"kitchen", "enter")
        assert [st.store.get(i).id for i in st.view] == ["toy/001"]
        await press(pilot, "escape")  # clear the filter: the cursor stays on the instruction it was on
        assert len(st.view) == 6 and st.store.get(st.view[st.row]).id == "toy/001"
        await press(pilot, "k", "enter", "t")
        await pick(pilot, "Placing")  # toy/000 now has a task without arguments (TG301)
        await press(pilot, "escape", "slash", "ctrl+u", *"problem:TG301", "enter")
        assert [st.store.get(i).id for i in st.view] == ["toy/000"]
        # opening and d/n walk the filtered queue
        await press(pilot, "enter", "n")
        assert st.current == 0  # nothing after it in this view
        await press(pilot, "q")
    assert [t.type for t in saved(corpus)["toy/000"].tasks] == ["Placing"]


@sync
async def test_typing_in_pickers_and_search_never_runs_commands(corpus):
    """Keys such as q, u and d are letters inside a picker or the search box, not commands."""
    app = app_for(corpus)
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "slash", *"quid", "escape")
        assert app.is_running and len(app.state.view) == 6
        await press(pilot, "enter", "t", *"qud")
        assert isinstance(app.screen, PickerScreen) and app.state.undo_stack == []
        await press(pilot, "escape")  # cancel: nothing changes
        assert isinstance(app.screen, InstructionScreen)
        await press(pilot, "q")
    assert saved(corpus)["toy/000"].tasks == ()


@sync
async def test_help_lists_every_key_and_keys_are_configurable(tmp_path):
    from annotator.keys import ACTIONS, load_keymap

    corpus = make_corpus(tmp_path / "c")
    key_file = tmp_path / "keys.toml"
    key_file.write_text('"instruction.task" = "T"\n"app.quit" = "Q"\n')
    app = app_for(corpus, keymap=load_keymap(key_file))
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "question_mark")
        assert isinstance(app.screen, HelpScreen)
        table = app.screen.keys
        assert table["instruction.task"] == "T" and len(table) == len(ACTIONS)
        await press(pilot, "escape", "enter", "t")
        assert isinstance(app.screen, InstructionScreen)  # t no longer marks a task
        await press(pilot, "T")
        await pick(pilot, "Motion")
        await press(pilot, "q")
        assert app.is_running  # q was rebound
        await press(pilot, "Q")
    assert [t.type for t in saved(corpus)["toy/000"].tasks] == ["Motion"]


@sync
async def test_journal_replayed_on_start_and_says_so(corpus):
    state = AnnotatorState.open(corpus, annotator="ann1")
    app = AnnotatorApp(state)
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "enter", "t")
        await pick(pilot, "Placing")
        # no save: the app stops as if the process died (the journal holds the edit)
    state.close()
    assert saved(corpus)["toy/000"].tasks == ()
    state2 = AnnotatorState.open(corpus, annotator="ann1")
    assert "recovered 1 unsaved change " in state2.message
    app2 = AnnotatorApp(state2)
    async with app2.run_test(size=SIZE, notifications=True) as pilot:
        await pilot.pause()
        assert any("recovered" in n.message for n in app2._notifications)
        await press(pilot, "q")
    assert [t.type for t in saved(corpus)["toy/000"].tasks] == ["Placing"]


@sync
async def test_release_csv_saved_to_a_canonical_folder(tmp_path):
    from tage_data.codecs.release_csv import write_release_csv

    release = tmp_path / "release" / "data"
    write_release_csv(release / "train.csv", [("put the mug on the shelf", "0 0 Placing; 2 2 Theme", "<placing> put <theme> mug:unk")])
    write_release_csv(release / "dev.csv", [("open the door", "0 0 Opening;2 2 Container_portal", "<opening> open <container_portal> door:door")])
    out = tmp_path / "annotated"
    app = AnnotatorApp(AnnotatorState.open(tmp_path / "release", save_to=out, annotator="ann1"))
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "enter", "down", "right", "right", "right", "right", "a")  # task 1, then "shelf"
        await pick(pilot, "Goal")
        await press(pilot, "q")
    s = saved(out)
    assert set(s) == {"tage-release/train/0001", "tage-release/dev/0001"}
    args = s["tage-release/train/0001"].tasks[0].arguments
    assert [(a.type, a.span.start) for a in args] == [("Theme", 2), ("Goal", 4)]
    manifest = json.loads((out / "manifest.json").read_text())
    assert {f["split"] for f in manifest["files"]} == {"train", "dev"}


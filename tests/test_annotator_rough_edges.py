"""The rough edges a new annotator found (issue items 3-12), each pinned by a test."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tage_data.errors import InputError
from tage_data.model import Argument, GroundingLayer, Instruction, Span, Task, tokenize

pytest.importorskip("textual")  # the app and its screens are built on Textual

from _annotator_helpers import annotated, make_corpus, plain, press, sync
from annotator.app import AnnotatorApp
from annotator.fuzzy import rank
from annotator.keys import conflicts, default_keys, load_keymap
from annotator.screens.confirm import ConfirmScreen
from annotator.screens.picker import PickerScreen
from annotator.state import AnnotatorState, Filter
from annotator.widgets.queue_list import QueueList

pytestmark = pytest.mark.extra("annotator")

SIZE = (110, 32)


def app_for(corpus: Path, **kw) -> AnnotatorApp:
    return AnnotatorApp(AnnotatorState.open(corpus, annotator="new"), **kw)


def shown(app, selector: str) -> str:
    return str(app.screen.query_one(selector).render())


def four_tasks(i: int = 20) -> Instruction:
    text = "go to the kitchen then open the fridge then take the milk then close the fridge door now"
    toks = tokenize(text)
    t = lambda s, ty, args: Task(span=Span(start=s, end=s), type=ty,  # noqa: E731
                                 arguments=tuple(Argument(span=Span(start=a, end=a), type=at) for a, at in args))
    tasks = (t(0, "Motion", [(3, "Goal")]), t(5, "Opening", [(7, "Container_portal")]),
             t(9, "Picking", [(11, "Theme"), (7, "Source")]), t(13, "Opening", [(15, "Container_portal"), (16, "Theme")]))
    return Instruction(id=f"toy/{i:03d}", text=text, tokens=toks, split="train", tasks=tasks)


# --- 3. v redraws the tokens with the other layer at once ----------------------------------------------------

@sync
async def test_switching_the_layer_redraws_the_tokens_at_once(tmp_path):
    two = annotated(9).model_copy(update={"grounding": (
        GroundingLayer(vocabulary="tage-release@1", tags=("O", "O", "O", "B-cup") + ("O",) * 6),
        GroundingLayer(vocabulary="other@1", tags=("O", "O", "O", "B-vessel") + ("O",) * 6))})
    app = app_for(make_corpus(tmp_path / "c", [two]))
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, *["j"] * 5, "enter")
        assert "cup" in shown(app, "#tokens") and "vessel" not in shown(app, "#tokens")
        await press(pilot, "v")  # no cursor move after it
        assert "vessel" in shown(app, "#tokens") and "other@1" in shown(app, "#tokens")
        assert "→ vessel" in shown(app, "#tree")  # the arguments' groundings follow the layer too
        await press(pilot, "q")


# --- 4. the tree scrolls to the element chosen or added ------------------------------------------------------

@sync
async def test_the_tree_scrolls_to_the_current_element(tmp_path):
    app = app_for(make_corpus(tmp_path / "c", [four_tasks()]))
    async with app.run_test(size=(60, 20)) as pilot:
        await press(pilot, *["j"] * 5, "enter", *["down"] * 10)
        await pilot.pause()
        tree, box = app.screen.query_one("#tree"), app.screen.query_one("#tree-box")
        visible = lambda: box.scroll_offset.y <= tree.current_line < box.scroll_offset.y + box.size.height  # noqa: E731
        assert tree.current_line == 9 and box.size.height < 10  # the last element is below the box's first screenful
        assert visible()
        await press(pilot, *["up"] * 8)
        await pilot.pause()
        assert tree.current_line == 1 and visible()
        await press(pilot, *["down"] * 10, "end", "a", *"Manner", "enter")  # an element added at the end
        await pilot.pause()
        assert tree.current_line == 10 and visible()
        await press(pilot, "escape", "q")


# --- 5. row numbers in a filtered queue --------------------------------------------------------------------

@sync
async def test_row_numbers_are_the_rows_of_the_filtered_queue(tmp_path):
    placing = [annotated(10 + k) for k in range(3)]
    app = app_for(make_corpus(tmp_path / "c", placing))
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, *["j"] * 7)  # rows 6..8 hold the three instructions; all drawn once
        await press(pilot, "slash", *"type:placing", "enter")
        queue = app.screen.query_one(QueueList)
        rows = [queue.render_line(y).text.split()[0] for y in range(3)]
        assert rows == ["1", "2", "3"]
        await press(pilot, "q")


# --- 6. a key bound twice is refused at start ----------------------------------------------------------------

def test_a_key_file_binding_one_key_twice_is_refused(tmp_path):
    assert conflicts(default_keys()) == []
    f = tmp_path / "keys.toml"
    f.write_text('# mine\n"instruction.task" = "T"\n"instruction.argument" = "d"\n')
    with pytest.raises(InputError) as e:
        load_keymap(f)
    assert "instruction.argument" in e.value.message and "instruction.done" in e.value.message
    assert e.value.line == 3 and "another key" in e.value.fix
    f.write_text('"app.undo" = "t"\n')  # the instruction screen's t would hide undo there
    with pytest.raises(InputError, match="bound to both"):
        load_keymap(f)


# --- 8. pickers rank exact names, then the context's types ---------------------------------------------------

def test_picker_ranking_exact_first_then_what_the_context_prefers():
    from tage_data.inventory import DEFAULT_VOCABULARY, load_inventory, load_vocabulary

    classes = [c.name for c in load_vocabulary(DEFAULT_VOCABULARY).classes]
    assert rank("pot", classes)[:2] == ["pot", "potato"]
    assert rank("door", classes)[0] == "door"
    args = list(load_inventory().argument_types)
    assert rank("contai", args)[0] == "Container_portal"  # equal matches: the shorter name
    assert rank("contai", args, prefer={"Containing_object"})[0] == "Containing_object"  # the task's usual one
    assert rank("goal", args)[:2] == ["Goal", "coGoal"]
    assert rank("state", args)[:2] == ["Desired_state", "Operational_state"]  # word starts before substrings


@sync
async def test_reuse_offers_the_spans_type_and_retype_shows_the_current_one(tmp_path):
    app = app_for(make_corpus(tmp_path / "c", [annotated()]))
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, *["j"] * 5, "enter", "down", "down")  # Picking's Theme "cup"
        await press(pilot, "e")
        assert isinstance(app.screen, PickerScreen) and app.screen.shown[0] == "Theme"
        assert "current type" in str(app.screen.query_one("#picker-options").get_option_at_index(0).prompt)
        await press(pilot, "escape", "down", "r", *"3-3", "enter")  # reuse "cup" for Placing
        assert app.screen.shown[0] == "Theme"  # the type "cup" already has, before Source and the rest
        await press(pilot, "escape", "q")


# --- 9. the footer and help fit ------------------------------------------------------------------------------

@sync
async def test_footer_shows_the_main_keys_and_help_keeps_its_text_readable(tmp_path):
    app = app_for(make_corpus(tmp_path / "c"))
    async with app.run_test(size=(120, 40)) as pilot:
        await press(pilot, "enter")
        await pilot.pause()
        footer = app.screen.query_one("Footer")
        visible = {k.key_display for k in footer.query("FooterKey") if 0 < k.region.width and k.region.right <= 120}
        for key in ("d", "!", "n", "p", "e", "b", "x", "t", "a", "g", "q"):
            assert key in visible, (key, visible)
        await press(pilot, "escape", "q")
    app = app_for(make_corpus(tmp_path / "d"))
    async with app.run_test(size=(80, 24)) as pilot:
        await press(pilot, "question_mark")
        table = app.screen.query_one("#help Static")
        text = "\n".join(strip.text for strip in table.render_lines(table.region.reset_offset))
        assert "binding id" not in text and "mark the selection as a task" in text  # room for the words
        await press(pilot, "escape", "q")


@sync
async def test_queue_ids_show_where_long_ids_differ(tmp_path):
    ids = [f"alfred/train/trial_T20190907_1741{k:02d}_375532/0/high_descs/{k % 3}" for k in range(6)]
    items = [plain(0, "go left").model_copy(update={"id": i}) for i in ids]
    from tage_data.corpus import write_corpus

    write_corpus(tmp_path / "c", items, name="alfred-like")
    app = app_for(tmp_path / "c")
    async with app.run_test(size=(100, 30)) as pilot:
        q = app.screen.query_one(QueueList)
        assert q.id_prefix == "alfred/train/trial_T20190907_"
        assert "ids start alfred/train/trial_T20190907_" in shown(app, "#title")
        rows = [q.render_line(y).text for y in range(6)]
        assert len({r.split()[2] for r in rows}) == 6  # every row's id differs on screen
        await press(pilot, "q")


# --- 10. home/end, find, filter errors, n/p in the queue, undo keeps the task ---------------------------------

@sync
async def test_home_end_and_find_move_the_token_cursor(tmp_path):
    app = app_for(make_corpus(tmp_path / "c"))
    async with app.run_test(size=SIZE) as pilot:
        st = app.state
        await press(pilot, "enter", "end")
        assert st.cursor == 6
        await press(pilot, "home", "shift+end")
        assert (st.selection.start, st.selection.end) == (0, 6)
        await press(pilot, "home", "f", *"mug", "enter")
        assert st.cursor == 3 and st.anchor is None
        await press(pilot, "F", *"shelf", "enter")
        assert (st.selection.start, st.selection.end) == (3, 6)
        await press(pilot, "escape", "q")


@sync
async def test_invalid_filter_terms_are_reported_and_n_p_move_in_the_queue(tmp_path):
    app = app_for(make_corpus(tmp_path / "c"))
    async with app.run_test(size=SIZE) as pilot:
        st = app.state
        for bad, says in (("status:finished", "unknown status"), ("problem:bogus", "unknown problem"),
                          ("type:Dancing", "unknown task type"), ("colour:red", "unknown filter term")):
            await press(pilot, "slash", "ctrl+u", *bad, "enter")
            box = app.screen.query_one("#search")
            assert box.display and box.has_class("-invalid") and says in st.message, bad
            await press(pilot, "escape")
        await press(pilot, "n", "n", "p")
        assert st.row == 1
        await press(pilot, "end")
        assert st.row == 4
        await press(pilot, "q")


def test_text_filter_prefilters_bytes_and_finds_the_same(tmp_path):
    state = AnnotatorState.open(make_corpus(tmp_path / "c", [annotated()]), annotator="x")
    state.open_instruction(1)
    state.add_task("Motion")  # an edited instruction is found from the overlay, not the bytes
    slow = lambda f: [i for i in range(len(state.store)) if state.matches(i, f)]  # noqa: E731
    for q in ("the", "kitchen", "TOY/00", "type:motion", "type:Picking cup", "up the", "zzz"):
        flt = Filter.parse(q)
        assert state.compute_view(flt) == slow(flt), q
    seen = []
    state.compute_view(Filter.parse("problem:any"), progress=lambda done, of: seen.append((done, of)))
    assert seen == [(0, 6)]
    state.close()


def test_undo_gives_back_the_task_the_edit_was_made_in(tmp_path):
    state = AnnotatorState.open(make_corpus(tmp_path / "c", [annotated()]), annotator="x")
    state.open_instruction(5)
    state.move_element(3)  # task 2 (Placing)
    assert state.element_path == (1,)
    state.move_cursor_to(9)
    state.add_argument("coGoal")
    state.undo()
    assert state.element_path == (1,) and state.current_task == 1  # the next a goes to Placing again
    state.redo()
    assert state.element_path == (1, 2)
    state.close()


# --- 11. small things --------------------------------------------------------------------------------------------

@sync
async def test_small_things(tmp_path):
    corpus = make_corpus(tmp_path / "c", [annotated()])
    app = app_for(corpus)
    async with app.run_test(size=SIZE) as pilot:
        st = app.state
        await press(pilot, "enter", "t", *"Placing", "enter", "a", *"Theme", "enter", "a", *"Theme", "enter", "d")
        assert isinstance(app.screen, ConfirmScreen) and "1 validation error." in str(app.screen.question)
        await press(pilot, "y")
        assert st.current == 1 and st.progress()[2] == 1  # d moved on; one done this session
        await press(pilot, "p", "exclamation_mark", *"unsure", "enter")
        assert st.progress()[2] == 0  # not -1
        await press(pilot, "escape", "end", "enter", "d")
        assert st.current == 5 and "that was the last instruction" in st.message
        assert "└ Goal" in shown(app, "#tree") and "├ Theme" in shown(app, "#tree")
        await press(pilot, "q")


def test_corrupt_line_message_says_the_column_of_the_file_line(tmp_path):
    corpus = make_corpus(tmp_path / "c", [plain(10 + i, "go to the door") for i in range(5)])
    lines = (corpus / "train.jsonl").read_text().splitlines()
    lines[7] = lines[7][:30]
    (corpus / "train.jsonl").write_text("\n".join(lines) + "\n")
    state = AnnotatorState.open(corpus, annotator="x")
    with pytest.raises(InputError) as e:
        state.store.get(7)
    cut = len(lines[7].rstrip())  # the record ends there: pydantic reads to its end
    assert e.value.line == 8 and f"column {cut}" in e.value.message and " at line" not in e.value.message
    state.close()


def test_the_lock_message_says_who_holds_it_and_killed_saves_leave_nothing(tmp_path):
    corpus = make_corpus(tmp_path / "c")
    first = AnnotatorState.open(corpus, annotator="alice")
    with pytest.raises(InputError) as e:
        AnnotatorState.open(corpus, annotator="bob")
    assert f"alice, process {os.getpid()}" in e.value.message
    first.close()
    (tmp_path / ".c.abc123.tmp").mkdir()  # what a first save killed half-way leaves beside the corpus
    (tmp_path / ".c.abc123.tmp" / "train.jsonl").write_bytes(b"x" * 1000)
    again = AnnotatorState.open(corpus, annotator="bob")
    assert not (tmp_path / ".c.abc123.tmp").exists() and "removed 1 file an interrupted save" in again.message
    again.close()


# --- 12. what a brat or INCEpTION user misses ----------------------------------------------------------------

@sync
async def test_tree_shows_groundings_shared_spans_and_pronouns(tmp_path):
    text = "pick up the book and bring it to me"
    toks = tokenize(text)
    book = Span(start=3, end=3)
    ins = Instruction(id="toy/020", text=text, tokens=toks, split="train", tasks=(
        Task(span=Span(start=0, end=1), type="Picking", arguments=(Argument(span=book, type="Theme"),)),
        Task(span=Span(start=5, end=5), type="Bringing", arguments=(Argument(span=book, type="Theme"),
                                                                      Argument(span=Span(start=8, end=8), type="Recipient")))),
        grounding=(GroundingLayer(vocabulary="tage-release@1", tags=("O",) * 3 + ("B-book",) + ("O",) * 5),))
    app = app_for(make_corpus(tmp_path / "c", [ins]))
    async with app.run_test(size=(110, 34)) as pilot:
        await press(pilot, *["j"] * 5, "enter", "down", "down")  # Picking's Theme "book"
        tree = shown(app, "#tree")
        assert "'book' → book" in tree and "→ unk" in tree  # the Recipient "me" is not grounded
        assert tree.count("≡ shared") == 1  # Bringing's Theme uses the chosen span
        assert "'it' 6 points here" in tree
        neighbours = shown(app, "#neighbours")
        assert "find my blue umbrella" in neighbours and "end of the queue" in neighbours
        await press(pilot, "escape", "q")

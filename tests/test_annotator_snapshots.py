"""Snapshots of the main screens at a fixed terminal size (pytest-textual-snapshot; update them with
``pytest tests/test_annotator_snapshots.py --snapshot-update`` after checking the change is wanted)."""

from __future__ import annotations

import pytest

pytest.importorskip("textual")  # the app and its screens are built on Textual

from _annotator_helpers import annotated, make_corpus
from annotator.app import AnnotatorApp
from annotator.state import AnnotatorState

pytestmark = pytest.mark.extra("annotator")

SIZE = (100, 30)


@pytest.fixture
def app(tmp_path, monkeypatch):
    # a relative path keeps tmp_path out of the screen
    monkeypatch.chdir(tmp_path)
    make_corpus(tmp_path / "corpus", [annotated()])
    state = AnnotatorState.open("corpus", annotator="snap", clock=lambda: 0.0)
    yield AnnotatorApp(state)
    state.close()


def test_queue_screen(snap_compare, app):
    assert snap_compare(app, press=["j", "j"], terminal_size=SIZE)


def test_instruction_screen_with_tree_grounding_and_problems(snap_compare, app):
    # the annotated instruction: two tasks sharing "cup", grounding under the tokens; then a task with no
    # arguments on "on the" (a selection), so that the tree and the problems panel show findings
    press = ["j"] * 5 + ["enter"] + ["right"] * 7 + ["shift+right", "t", "M", "o", "t", "enter", "shift+left"]
    assert snap_compare(app, press=press, terminal_size=SIZE)


def test_argument_picker_with_usual_types_and_guidelines(snap_compare, app):
    press = ["j"] * 5 + ["enter", "down", "right", "right", "right", "a", "t"]
    assert snap_compare(app, press=press, terminal_size=SIZE)


def test_help_screen(snap_compare, app):
    assert snap_compare(app, press=["question_mark"], terminal_size=SIZE)


def test_instruction_screen_at_60x20_keeps_the_current_element_in_view(snap_compare, tmp_path, monkeypatch):
    # four tasks do not fit the tree's box at 60x20: with the last element chosen, the box has scrolled
    from test_annotator_rough_edges import four_tasks

    monkeypatch.chdir(tmp_path)
    make_corpus(tmp_path / "corpus", [four_tasks()])
    state = AnnotatorState.open("corpus", annotator="snap", clock=lambda: 0.0)
    try:
        assert snap_compare(AnnotatorApp(state), press=["j"] * 5 + ["enter"] + ["down"] * 10, terminal_size=(60, 20))
    finally:
        state.close()


def test_instruction_screen_with_suggestions(snap_compare, tmp_path, monkeypatch):
    # a model's suggestions below the tree (dim italic, ?, scores) and as a row under the tokens; the Placing
    # task accepted (y), the cursor on the next suggestion
    from _annotator_helpers import with_suggestions

    monkeypatch.chdir(tmp_path)
    make_corpus(tmp_path / "corpus", [with_suggestions()])
    state = AnnotatorState.open("corpus", annotator="snap", clock=lambda: 0.0)
    try:
        assert snap_compare(AnnotatorApp(state), press=["j"] * 5 + ["enter", "down", "y"], terminal_size=SIZE)
    finally:
        state.close()

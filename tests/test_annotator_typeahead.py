"""Keys typed ahead of a screen reach that screen, in order (issue: "a m a n enter" added Agent, not Manner).

Every picker-opening key is sent in one burst with a type name and enter, while every picker and prompt
is slowed down on purpose (its mount waits, as on a loaded machine, or blocks the event loop): the
intended label must come out every time.
"""

from __future__ import annotations

import asyncio
import time
from pathlib import Path

import pytest

from tage_data.model import Span, Status

pytest.importorskip("textual")  # the app and its screens are built on Textual

from _annotator_helpers import annotated, burst, make_corpus, press, saved, sync
from annotator.app import AnnotatorApp
from annotator.screens.instruction import InstructionScreen
from annotator.screens.note import PromptScreen
from annotator.screens.picker import PickerScreen
from annotator.state import AnnotatorState

pytestmark = pytest.mark.extra("annotator")

SIZE = (110, 32)
ENTER = "enter"


def slow_screens(monkeypatch, how: str, seconds: float = 0.3) -> None:
    """Make every picker and prompt slow to become ready: ``wait`` (its mount awaits, the app keeps running)
    or ``block`` (its mount blocks the event loop, so keys pile up unread)."""
    def slowed(original):
        async def on_mount(self) -> None:
            if how == "wait":
                await asyncio.sleep(seconds)
            else:
                time.sleep(seconds)
            original(self)
        return on_mount

    for cls in (PickerScreen, PromptScreen):
        monkeypatch.setattr(cls, "on_mount", slowed(cls.on_mount))


@pytest.fixture(params=["wait", "block"])
def slow(request, monkeypatch):
    slow_screens(monkeypatch, request.param)
    return request.param


def app_for(corpus: Path) -> AnnotatorApp:
    return AnnotatorApp(AnnotatorState.open(corpus, annotator="fast"))


@sync
async def test_every_picker_key_typed_ahead_gets_the_intended_label(tmp_path, slow):
    corpus = make_corpus(tmp_path / "c", [annotated()])
    app = app_for(corpus)
    async with app.run_test(size=SIZE) as pilot:
        st = app.state
        await burst(pilot, ENTER, "t", *"Placing", ENTER)  # open "put the red mug on the shelf", task on "put"
        assert isinstance(app.screen, InstructionScreen) and [t.type for t in st.instruction.tasks] == ["Placing"]
        # the bursts: a m a n enter must add Manner (not Agent, the first entry)
        await burst(pilot, "right", "right", "a", *"man", ENTER)
        assert [a.type for a in st.instruction.tasks[0].arguments] == ["Manner"]
        await burst(pilot, "e", *"theme", ENTER)  # retype the current argument
        assert [a.type for a in st.instruction.tasks[0].arguments] == ["Theme"]
        await burst(pilot, "m", *"isColour", ENTER)  # a modifier on it
        assert [m.type for m in st.instruction.tasks[0].arguments[0].modifiers] == ["isColour"]
        await burst(pilot, "g", *"door", ENTER)  # grounding the selected token ("red") as door, not alarm_clock
        assert st.instruction.layer("tage-release@1").tags[2] == "B-door"
        await burst(pilot, "f", *"shelf", ENTER, "a", *"goal", ENTER)  # find a token, then an argument on it
        assert [(a.type, a.span.start) for a in st.instruction.tasks[0].arguments] == [("Theme", 2), ("Goal", 6)]
        await burst(pilot, "up", "up", "r", *"6-6", ENTER, *"coGoal", ENTER)  # reuse: two pickers in one burst
        assert [a.type for a in st.instruction.tasks[0].arguments] == ["Theme", "Goal", "coGoal"]
        await burst(pilot, "c", *"checked twice", ENTER)  # a note
        assert st.instruction.notes == ("checked twice",)
        await burst(pilot, "exclamation_mark", *"which shelf", ENTER)  # needs review, with the reason
        assert st.instruction.status is Status.needs_review and st.instruction.notes[-1] == "which shelf"
        await burst(pilot, "escape", "slash", *"kitchen", ENTER)  # the queue's filter box
        assert [st.store.get(i).id for i in st.view] == ["toy/001"]
        await press(pilot, "q")
    ins = saved(corpus)["toy/000"]
    assert [(a.type, a.span) for a in ins.tasks[0].arguments] == [
        ("Theme", Span(start=2, end=2)), ("Goal", Span(start=6, end=6)), ("coGoal", Span(start=6, end=6))]


@sync
async def test_a_whole_instruction_typed_in_one_burst(tmp_path, slow):
    """Everything from opening to done in one burst: the result equals typing it slowly."""
    corpus = make_corpus(tmp_path / "c")
    app = app_for(corpus)
    keys = [ENTER, "t", *"Placing", ENTER, "right", "right", "shift+right", "a", *"Theme", ENTER,
            "f", *"shelf", ENTER, "a", *"Goal", ENTER, "g", *"shelf", ENTER, "d"]
    async with app.run_test(size=SIZE) as pilot:
        await burst(pilot, *keys)
        assert app.state.current == 1  # d marked it done and went on
        await press(pilot, "q")
    ins = saved(corpus)["toy/000"]
    assert [(a.type, a.span.start, a.span.end) for a in ins.tasks[0].arguments] == [("Theme", 2, 3), ("Goal", 6, 6)]
    assert ins.layer("tage-release@1").tags[6] == "B-shelf" and ins.status is Status.done


@sync
async def test_keys_after_a_refused_picker_key_are_dropped_not_run_as_commands(tmp_path):
    """"a" without a current task opens no picker: "d" and "n" typed after it must not mark done or move on."""
    corpus = make_corpus(tmp_path / "c")
    app = app_for(corpus)
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, ENTER)
        await burst(pilot, "a", *"dn", ENTER)
        assert app.state.current == 0 and app.state.instruction.status is Status.todo
        assert "ignored 3 keys" in app.state.message
        await press(pilot, "q")


@sync
async def test_enter_chooses_from_the_text_typed_and_never_on_no_match(tmp_path, monkeypatch):
    corpus = make_corpus(tmp_path / "c")
    app = app_for(corpus)
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, ENTER, "t", *"zzz", ENTER)
        assert isinstance(app.screen, PickerScreen) and app.state.instruction.tasks == ()  # nothing matches
        # the list lags behind the text (its refill has not run): enter must still go by the text
        monkeypatch.setattr(PickerScreen, "on_input_changed", lambda self, event: None)
        await press(pilot, "backspace", "backspace", "backspace", *"Moti", ENTER)
        assert [t.type for t in app.state.instruction.tasks] == ["Motion"]
        await press(pilot, "q")

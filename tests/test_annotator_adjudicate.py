"""Adjudication in the annotator (issue 15): two annotators' queues from `tage assign`, annotated with planted
differences through the pilot (the real `tage annotate` command, its app driven key by key), `tage agree`
reporting exactly those differences, and `tage annotate --adjudicate` resolving them through the pilot into a
merged corpus that validates clean and records whose version was kept."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import pytest

from tage_data.agreement.merge import MERGE_KEY, alternatives_of, merge_instruction, parse_strategy
from tage_data.corpus import write_corpus
from tage_data.model import Argument, GroundingLayer, Modifier, Span, Status, Task

pytest.importorskip("textual")  # the app and its screens are built on Textual

from _annotator_helpers import files_state, make_corpus, plain, press, saved, sync
from annotator.app import AnnotatorApp
from annotator.screens.instruction import InstructionScreen
from annotator.screens.picker import PickerScreen
from annotator.state import AnnotatorState

pytestmark = pytest.mark.extra("annotator")

SIZE = (110, 32)
VOCAB = "tage-release@1"


def typed(name: str) -> list[str]:
    """A picker's filter typed, then enter."""
    return [*name, "enter"]


def scripted(monkeypatch, keys: list[str], seen: dict | None = None) -> None:
    """Make `tage annotate` run its app under Textual's pilot, pressing ``keys`` one at a time, instead of in a
    terminal; ``seen`` gets the app (to look at its state after the run)."""

    def run(self, *args, **kwargs):
        async def go():
            async with self.run_test(size=SIZE) as pilot:
                if seen is not None:
                    seen["app"] = self
                await press(pilot, *keys)

        asyncio.run(go())

    monkeypatch.setattr(AnnotatorApp, "run", run)


# What each annotator does, instruction by instruction (the toy queue's order; `d` goes on to the next one).
# The planted differences: toy/000 the Theme's span, toy/001 the task's type, toy/003 the Theme's span again;
# toy/002 is annotated alike, toy/004 by nobody.
ANA = ["enter",
       "t", *typed("Placing"), "right", "right", "shift+right", "a", *typed("Theme"), "d",  # Theme "red mug"
       "t", *typed("Motion"), "right", "right", "right", "a", *typed("Goal"), "d",
       "shift+right", "t", *typed("Changing"), "right", "right", "a", *typed("Device"), "g", *typed("lamp"), "d",
       "shift+right", "t", *typed("Picking"), "right", "right", "a", *typed("Theme"), "d",  # Theme "book"
       "q"]
BEN = ["enter",
       "t", *typed("Placing"), "right", "right", "right", "a", *typed("Theme"), "d",  # Theme "mug"
       "t", *typed("Bringing"), "right", "right", "right", "a", *typed("Goal"), "d",  # Bringing, not Motion
       "shift+right", "t", *typed("Changing"), "right", "right", "a", *typed("Device"), "g", *typed("lamp"), "d",
       "shift+right", "t", *typed("Picking"), "right", "shift+right", "a", *typed("Theme"), "d",  # "the book"
       "q"]
# The adjudicator: the disagreements come first (toy/000, toy/001, toy/003).
ADJUDICATE = ["enter",
              # toy/000: ana's whole version; undone and redone (journaled and undoable like any edit)
              "w", *typed("ana"), "u", "ctrl+r", "n",
              # toy/001: ben's version of the one element that differs (the task, with its argument)
              "o", *typed("ben"), "d",
              # toy/003: edited freely: the Theme as ana has it, plus the Bringing task both missed
              "down", "right", "right", "right", "a", *typed("Theme"),
              "right", "right", "t", *typed("Bringing"), "r", *typed("3-3"), *typed("Theme"), "d",
              "q"]


@pytest.fixture
def queues(tmp_path, tage) -> Path:
    make_corpus(tmp_path / "queue")
    code, out, err = tage("assign", tmp_path / "queue", "--annotators", "ana,ben", "--overlap", "1", "--seed", "3",
                          "-o", tmp_path / "asg")
    assert code == 0, err
    return tmp_path / "asg"


def test_assign_annotate_agree_adjudicate_validate(queues, tage, monkeypatch, tmp_path):
    ana, ben, merged = queues / "ana", queues / "ben", tmp_path / "merged"
    for folder, keys, who in ((ana, ANA, "ana"), (ben, BEN, "ben")):
        scripted(monkeypatch, keys)
        code, out, err = tage("annotate", folder, "--annotator", who)
        assert code == 0, out + err
    a, b = saved(ana), saved(ben)
    assert [a[f"toy/00{i}"].status for i in range(5)] == [Status.done] * 4 + [Status.todo]
    assert a["toy/002"].tasks == b["toy/002"].tasks and a["toy/002"].grounding == b["toy/002"].grounding

    # tage agree: exactly the planted differences
    code, out, err = tage("agree", ana, ben, "--json")
    assert code == 0, err
    report = json.loads(out)
    pair = report["pairs"][0]
    assert (pair["a"], pair["b"], pair["compared"]) == ("ana", "ben", 4)  # toy/004: nobody worked on it
    # tasks: ana Placing Motion Changing Picking, ben Placing Bringing Changing Picking
    assert pair["tiers"]["task"] == {"f1_exact": 0.75, "f1_relaxed": 0.75, "exact": 3, "relaxed": 3, "a": 4, "b": 4}
    # arguments: only Changing/Device agrees exactly; both Themes overlap (relaxed); Motion/Goal never matches
    assert pair["tiers"]["argument"] == {"f1_exact": 0.25, "f1_relaxed": 0.75, "exact": 1, "relaxed": 3, "a": 4, "b": 4}
    assert pair["tiers"]["modifier"]["a"] == pair["tiers"]["modifier"]["b"] == 0
    shown = {d["id"]: {v["name"]: v["only_here"] for v in d["versions"]} for d in report["disagreements"]["shown"]}
    assert set(shown) == {"toy/000", "toy/001", "toy/003"}

    def only(version: list[dict], tier: str) -> list[str]:
        return [x["item"] for x in version if x["tier"] == tier]

    assert only(shown["toy/000"]["ana"], "argument") == ['Placing 0-0 "put" → Theme 2-3 "red mug"']
    assert only(shown["toy/000"]["ben"], "argument") == ['Placing 0-0 "put" → Theme 3-3 "mug"']
    assert only(shown["toy/001"]["ana"], "task") == ['Motion 0-0 "go"']
    assert only(shown["toy/001"]["ben"], "task") == ['Bringing 0-0 "go"']
    assert only(shown["toy/003"]["ana"], "argument") == ['Picking 0-1 "pick up" → Theme 3-3 "book"']
    assert only(shown["toy/003"]["ben"], "argument") == ['Picking 0-1 "pick up" → Theme 2-3 "the book"']
    assert all(x["tier"] != "task" for d in ("toy/000", "toy/003") for v in shown[d].values() for x in v)

    # tage annotate --adjudicate: merged into OUT, the disagreements first, resolved through the pilot
    seen: dict = {}
    scripted(monkeypatch, ADJUDICATE, seen)
    code, out, err = tage("annotate", "--adjudicate", ana, ben, "-o", merged, "--annotator", "cat")
    assert code == 0, out + err
    assert "3 disagreements" in err and f"saved to {merged}" in err  # what it did, on stderr
    state = seen["app"].state
    assert [state.store.get(i).id for i in state.view[:3]] == ["toy/000", "toy/001", "toy/003"]
    assert len(state.undo_stack) == 7  # w, o, d, then a, t, r, d: every take and edit is one change

    m = saved(merged)
    assert all(m[f"toy/00{i}"].status is Status.done for i in range(4)) and m["toy/004"].status is Status.todo
    assert all(m[f"toy/00{i}"].annotator == "cat" for i in (0, 1, 3))
    # toy/000 is ana's version, and says so
    assert m["toy/000"].tasks == a["toy/000"].tasks
    assert m["toy/000"].provenance.extra[MERGE_KEY]["kept"] == "ana"
    # toy/001 is ben's: taking his version of the one differing element made it his version as a whole
    rec = m["toy/001"].provenance.extra[MERGE_KEY]
    assert m["toy/001"].tasks == b["toy/001"].tasks and rec["kept"] == "ben"
    assert [(d["tier"], d["kept"]) for d in rec["decisions"]] == [("task", ["ben"])]
    # toy/003 is nobody's: ana's Theme kept, a task added
    rec = m["toy/003"].provenance.extra[MERGE_KEY]
    assert "kept" not in rec and rec["edited"] is True
    assert [(d["tier"], d["kept"]) for d in rec["decisions"]] == [("argument", ["ana"])]
    assert [(t.type, [(x.type, x.span.start, x.span.end) for x in t.arguments]) for t in m["toy/003"].tasks] == [
        ("Picking", [("Theme", 3, 3)]), ("Bringing", [("Theme", 3, 3)])]
    # nothing anyone annotated is lost: the alternatives stay
    assert [x["name"] for x in rec["alternatives"]] == ["ana", "ben"]

    code, out, err = tage("validate", merged)
    assert code == 0, out + err

    # running the same command again continues the adjudication in OUT: nothing is merged over it
    before = files_state(merged)
    scripted(monkeypatch, ["q"])
    code, out, err = tage("annotate", "--adjudicate", ana, ben, "-o", merged, "--annotator", "cat")
    assert code == 0, out + err
    assert "continuing" in err and files_state(merged) == before


# --- the versions side by side, element by element --------------------------------------------------------

def disputed(tmp_path: Path):
    """A merged corpus of one instruction whose two versions differ in every way an element can: a task's type,
    an argument's span, a modifier, a grounding chunk."""
    text = "put the red mug on the shelf"
    base = plain(0, text, status=Status.done)
    red_mug, mug, shelf = Span(start=2, end=3), Span(start=3, end=3), Span(start=6, end=6)

    def layer(*tags: tuple[int, str]) -> tuple[GroundingLayer, ...]:
        t = ["O"] * 7
        for k, tag in tags:
            t[k] = tag
        return (GroundingLayer(vocabulary=VOCAB, tags=tuple(t)),)

    ana = base.model_copy(update={"tasks": (
        Task(span=Span(start=0, end=0), type="Placing", arguments=(
            Argument(span=red_mug, type="Theme", modifiers=(Modifier(span=Span(start=2, end=2), type="isColour"),)),
            Argument(span=shelf, type="Goal"))),), "grounding": layer((3, "B-cup"), (6, "B-shelf"))})
    ben = base.model_copy(update={"tasks": (
        Task(span=Span(start=0, end=0), type="Placing", arguments=(
            Argument(span=mug, type="Theme"), Argument(span=shelf, type="Goal", modifiers=(
                Modifier(span=Span(start=4, end=4), type="Relation"),)))),
        Task(span=Span(start=4, end=6), type="Being_located")), "grounding": layer((6, "B-shelf"))})
    ins, outcome = merge_instruction([("ana", ana), ("ben", ben)], parse_strategy("agreed"))
    assert outcome == "needs_review"
    write_corpus(tmp_path / "m", [ins, plain(1, "turn on the lamp")], name="m")
    return tmp_path / "m", ana, ben


def test_differences_side_by_side_and_taking_each_element(tmp_path):
    from annotator import versions

    folder, ana, ben = disputed(tmp_path)
    state = AnnotatorState.open(folder, annotator="cat")
    try:
        state.open_instruction(0)
        assert [a.name for a in state.versions] == ["ana", "ben"]
        rows = state.differences
        # agreed once (Placing, its Goal, the shelf chunk); each difference a row with every version's side
        assert [(r.tier, versions.describe_side(r, "ana"), versions.describe_side(r, "ben")) for r in rows] == [
            ("task", "–", "Being_located 4-6 'on the shelf'"),
            ("argument", "Theme 2-3 'red mug' [isColour 2-2 'red']", "Theme 3-3 'mug'"),
            ("modifier", "–", "Relation 4-4 'on'"),
            ("grounding", "cup 3-3 'mug'", "–"),
        ]
        assert rows[1].where == "Placing 0-0 'put'" and rows[2].where == "Placing 0-0 'put' → Goal 6-6 'shelf'"
        # the proposal (what both have) holds ben's side of the rows where ana has something ben has not
        assert [versions.holders(r, state.instruction) for r in rows] == [["ana"], [], ["ana"], ["ben"]]
        for k, name in enumerate(["ben", "ana", "ben", "ana"]):
            state.difference = k
            assert state.take_difference(name)
            assert versions.holders(rows[k], state.instruction) == [name]
        ins = state.instruction
        assert ins.grounding == ana.grounding
        placing, located = ins.tasks
        assert [(a.type, a.span, a.modifiers) for a in placing.arguments] == [  # in sentence order
            ("Theme", Span(start=2, end=3), ana.tasks[0].arguments[0].modifiers),
            ("Goal", Span(start=6, end=6), ben.tasks[0].arguments[1].modifiers)]
        assert located.type == "Being_located"
        rec = ins.provenance.extra[MERGE_KEY]
        assert [(d["tier"], d["kept"]) for d in rec["decisions"]] == [
            ("task", ["ben"]), ("argument", ["ana"]), ("modifier", ["ben"]), ("grounding", ["ana"])]
        assert rec["edited"] is True and "kept" not in rec
        assert ins.status is Status.needs_review  # element by element, d says when it is done
        # undo walks back take by take; the whole version takes everything at once
        for _ in range(4):
            assert state.undo()
        assert state.instruction.tasks == state.store.original(0).tasks
        assert state.take_version("ben")
        assert state.instruction.tasks == ben.tasks and state.instruction.status is Status.done
        assert state.instruction.provenance.extra[MERGE_KEY]["kept"] == "ben"
        assert [versions.holders(r, state.instruction) for r in rows] == [["ben"]] * 4
        assert not state.take_version("chi") and "no version of 'chi'" in state.message
    finally:
        state.close()


@sync
async def test_the_screen_shows_the_versions_marked_and_the_keys(tmp_path):
    folder, ana, ben = disputed(tmp_path)
    app = AnnotatorApp(AnnotatorState.open(folder, annotator="cat"))
    async with app.run_test(size=SIZE) as pilot:
        await press(pilot, "enter")
        assert isinstance(app.screen, InstructionScreen)
        panel = app.screen.query_one("#versions")
        assert panel.display
        text = panel.render_versions().plain
        assert "1 ana" in text and "2 ben" in text and "4 differences" in text
        assert "Being_located 4-6 'on the shelf'" in text and "Theme 2-3 'red mug'" in text
        tree = app.screen.query_one("#tree").render_tree().plain
        assert "Placing" in tree and "◆" not in tree  # the proposal: elements both have, unmarked
        await press(pilot, "j", "o")  # the second difference: the Theme
        assert isinstance(app.screen, PickerScreen) and app.screen.shown == ["1 ana", "2 ben"]
        await press(pilot, *typed("2"))
        assert "✔" in panel.render_versions().plain
        tree = app.screen.query_one("#tree").render_tree().plain
        assert "Theme  3-3 'mug'" in tree and "◆ ben" in tree  # an element only one version has, marked
        await press(pilot, "w", *typed("ana"))
        assert app.state.instruction.tasks == ana.tasks
        await press(pilot, "n")  # an instruction with one version: the panel is hidden, the keys say why
        assert not panel.display
        await press(pilot, "w")
        assert isinstance(app.screen, InstructionScreen) and "one version" in app.state.message
        await press(pilot, "q")
    assert saved(folder)["toy/000"].tasks == ana.tasks


def test_adjudicate_command_errors(tage, tmp_path):
    one = make_corpus(tmp_path / "one")
    code, out, err = tage("annotate", "--adjudicate", one, "-o", tmp_path / "m")
    assert code == 2 and "at least two" in err
    code, out, err = tage("annotate", one, make_corpus(tmp_path / "two"))
    assert code == 2 and "--adjudicate" in err
    code, out, err = tage("annotate", "--adjudicate", one, tmp_path / "two")
    assert code == 2 and "-o" in err
    code, out, err = tage("annotate", one, "-o", tmp_path / "m")
    assert code == 2 and "--save-to" in err
    # an OUT that holds another corpus is not merged over
    code, out, err = tage("annotate", "--adjudicate", one, tmp_path / "two", "-o", make_corpus(tmp_path / "other"))
    assert code == 2 and "not a merge of" in err


def test_merge_reads_back_a_copy_with_its_timestamp():
    from datetime import datetime, timezone

    when = datetime(2024, 5, 1, 12, 0, tzinfo=timezone.utc)
    a = plain(0, "open the door", status=Status.done, updated_at=when,
              tasks=(Task(span=Span(start=0, end=0), type="Opening"),))
    b = a.model_copy(update={"tasks": (Task(span=Span(start=0, end=0), type="Pushing"),)})
    ins, _ = merge_instruction([("ana", a), ("ben", b)], parse_strategy("agreed"))
    assert [x.instruction.updated_at for x in alternatives_of(ins)] == [when, when]


def test_three_versions_a_parent_gone_and_texts_that_differ(tmp_path):
    from annotator import versions

    text = "open the door"
    opening = Task(span=Span(start=0, end=0), type="Opening", arguments=(Argument(span=Span(start=2, end=2), type="Container_portal"),))
    ana = plain(0, text, status=Status.done, tasks=(opening,))
    ben = ana.model_copy(update={"tasks": (Task(span=Span(start=0, end=0), type="Opening", arguments=(
        Argument(span=Span(start=1, end=2), type="Container_portal"),)),)})
    chi = ana.model_copy(update={"tasks": (Task(span=Span(start=0, end=0), type="Opening"),)})
    three, _ = merge_instruction([("ana", ana), ("ben", ben), ("chi", chi)], parse_strategy("majority"))
    other = plain(1, "open the window", status=Status.done, tasks=(opening,))
    texts, outcome = merge_instruction([("ana", other), ("ben", other.model_copy(update={
        "text": "open a window", "tokens": ("open", "a", "window")}))], parse_strategy("agreed"))
    assert outcome == "needs_review+text"
    write_corpus(tmp_path / "m", [three, texts], name="m")
    state = AnnotatorState.open(tmp_path / "m", annotator="cat")
    try:
        state.open_instruction(0)
        (row,) = state.differences  # the argument: 2-2, 1-2 and nothing, in one row under the task all have
        assert (row.tier, [versions.describe_side(row, n) for n in ("ana", "ben", "chi")]) == (
            "argument", ["Container_portal 2-2 'door'", "Container_portal 1-2 'the door'", "–"])
        assert versions.holders(row, state.instruction) == ["chi"]  # no argument has a majority
        state.element = 0
        state.delete()  # the task every version has is gone: its argument row cannot be taken
        assert not state.take_difference("ana") and "no longer in the instruction" in state.message
        assert state.take_version("ben") and state.instruction.tasks == ben.tasks
        state.open_instruction(1)
        assert len(state.versions) == 2 and state.differences == []  # only a whole version can be taken
        assert state.take_version("ben") and state.instruction.tokens == ("open", "a", "window")
        assert state.instruction.provenance.extra[MERGE_KEY]["kept"] == "ben"
    finally:
        state.close()

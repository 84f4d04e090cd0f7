"""A model's suggestions in the annotator: drawn apart from annotations with their scores, accepted (y, A) and
rejected (x) through the journal like any edit, and the queue ordered and filtered by the model's confidence."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("textual")  # the app below is built on Textual

from hypothesis import HealthCheck, given, settings, strategies as st

from tage_data.errors import InputError
from tage_data.model import Span, Status
from tage_data.suggestions import pending

from _annotator_helpers import annotated, make_corpus, press, saved, sync, with_suggestions
from annotator import edits
from annotator.app import AnnotatorApp
from annotator.filters import Filter
from annotator.keys import BY_ID, conflicts, default_keys
from annotator.state import AnnotatorState
from annotator.widgets.task_tree import TaskTree
from annotator.widgets.tokens import TokenView

pytestmark = pytest.mark.extra("annotator")

SIZE = (110, 32)
SUGGESTED = 5  # the index of with_suggestions() in the corpus


@pytest.fixture
def corpus(tmp_path: Path) -> Path:
    return make_corpus(tmp_path / "corpus", [with_suggestions(), annotated()])


def app_for(corpus: Path) -> AnnotatorApp:
    return AnnotatorApp(AnnotatorState.open(corpus, annotator="ann1"))


async def open_suggested(pilot) -> None:
    await press(pilot, *["j"] * SUGGESTED, "enter")
    assert pilot.app.state.current == SUGGESTED


def test_y_and_A_are_free_keys_of_the_instruction_screen():
    keys = default_keys()
    assert (keys["instruction.accept"], keys["instruction.accept_all"]) == ("y", "A")
    assert BY_ID["instruction.delete"].keys == "x" and "reject" in BY_ID["instruction.delete"].description
    assert conflicts(keys) == []


@sync
async def test_suggestions_are_drawn_apart_with_their_scores(corpus):
    app = app_for(corpus)
    async with app.run_test(size=SIZE) as pilot:
        await open_suggested(pilot)
        tree = app.screen.query_one(TaskTree).render_tree()
        plain = tree.plain
        assert "suggested by toy-model (0.50)" in plain
        assert "? Placing  0-0 'put'  0.90" in plain and "? Theme  2-3 'red mug'" in plain and "0.70" in plain
        assert "? ground 'shelf' 6-6 → shelf  0.90" in plain
        # dim italic: never drawn like an accepted element
        line = next(k for k, ln in enumerate(plain.splitlines()) if "? Placing" in ln)
        start = sum(len(ln) + 1 for ln in plain.splitlines()[:line])
        styles = " ".join(str(s.style) for s in tree.spans if s.start <= start + 4 < s.end)
        assert "italic" in styles and "dim" in styles
        tokens = app.screen.query_one(TokenView).render_tokens(100).plain
        assert "?shelf" in tokens and "?Placing" in tokens and "?Theme" in tokens
        await press(pilot, "down")  # the first suggestion is chosen: its score is shown under the tokens
        assert "suggestion ?Placing 0.90" in app.screen.query_one(TokenView).render_tokens(100).plain
        await press(pilot, "q")


@sync
async def test_y_accepts_x_rejects_A_accepts_the_rest_and_u_undoes_each(corpus):
    app = app_for(corpus)
    async with app.run_test(size=SIZE) as pilot:
        st = app.state
        await open_suggested(pilot)
        original = st.instruction
        await press(pilot, "down", "y")  # accept the task: the cursor goes to the next suggestion (Theme)
        assert [(t.type, t.span) for t in st.instruction.tasks] == [("Placing", Span(start=0, end=0))]
        assert st.instruction.status is Status.in_progress
        await press(pilot, "x")  # reject Theme: the suggestion is gone, nothing is deleted
        assert [a.type for a in st.instruction.suggestions.tasks[0].arguments] == ["Goal"]
        assert st.instruction.tasks[0].arguments == ()
        assert "Theme" not in app.screen.query_one(TaskTree).render_tree().plain
        await press(pilot, "A")
        ins = st.instruction
        assert pending(ins) == [] and [a.type for a in ins.tasks[0].arguments] == ["Goal"]
        assert ins.layer("tage-release@1").tags[6] == "B-shelf"
        assert "suggested by" not in app.screen.query_one(TaskTree).render_tree().plain
        await press(pilot, "u")
        assert len(pending(st.instruction)) == 2
        await press(pilot, "u", "u")
        assert st.instruction == original
        await press(pilot, "ctrl+r", "ctrl+r", "ctrl+r", "d", "q")
    s = saved(corpus)["toy/007"]
    assert s.status is Status.done and [a.type for a in s.tasks[0].arguments] == ["Goal"]
    assert s.suggestions is not None and len(s.suggestions.tasks[0].arguments) == 1


@sync
async def test_y_without_a_chosen_suggestion_and_A_without_suggestions_say_why(corpus):
    app = app_for(corpus)
    async with app.run_test(size=SIZE) as pilot:
        st = app.state
        await press(pilot, "enter", "y")
        assert "no suggestion chosen" in st.message
        await press(pilot, "A")
        assert "has no suggestions" in st.message and st.undo_stack == []
        await press(pilot, "q")


@given(score=st.floats(0.0, 1.0), accept_first=st.integers(0, 4))
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_accepting_all_then_undoing_all_gives_back_the_instruction(tmp_path_factory, score, accept_first):
    folder = make_corpus(tmp_path_factory.mktemp("c") / "corpus", [with_suggestions(score=score)])
    state = AnnotatorState.open(folder, annotator="prop")
    try:
        state.open_instruction(SUGGESTED)
        before = state.instruction
        for _ in range(min(accept_first, len(state.pending))):  # some one by one (y), the rest at once (A)
            state.element = len(edits.elements(state.instruction))  # the first open suggestion's row
            assert state.accept_suggestion()
        state.accept_all_suggestions()
        assert state.pending == []
        while state.undo_stack:
            state.undo()
        assert state.instruction == before
        assert state.store.get(SUGGESTED) == before
    finally:
        state.close()


# --- the queue by the model's confidence -------------------------------------------------------------------

def queue_corpus(tmp_path: Path) -> Path:
    extra = [with_suggestions(7, score=0.8), with_suggestions(8, "open the fridge door", score=0.3),
             with_suggestions(10, "go to the kitchen", score=0.55)]
    return make_corpus(tmp_path / "corpus", extra)


def test_filter_terms_confidence_and_sort_parse_and_bad_ones_say_what_is_allowed():
    f = Filter.parse("sort:confidence confidence:<0.6")
    assert f.sort == "confidence" and f.confidence == ("<", 0.6) and f.describe() == "confidence:<0.6 sort:confidence"
    assert Filter.parse("confidence:>=0.25").confidence == (">=", 0.25)
    for bad, says in [("confidence:0.6", "confidence:<0.6"), ("confidence:<2", "0 to 1"), ("sort:length", "sort:confidence")]:
        with pytest.raises(InputError) as e:
            Filter.parse(bad)
        assert says in (e.value.fix or "")


def test_queue_sorts_by_uncertainty_and_filters_on_it(tmp_path):
    state = AnnotatorState.open(queue_corpus(tmp_path), annotator="t")
    try:
        ids = lambda flt: [state.store.get(i).id for i in state.compute_view(Filter.parse(flt))]  # noqa: E731
        assert ids("sort:confidence")[:3] == ["toy/008", "toy/010", "toy/007"]  # lowest first; the rest after
        assert len(ids("sort:confidence")) == 8
        assert ids("confidence:<0.6") == ["toy/008", "toy/010"]
        assert ids("confidence:<0.6 sort:confidence") == ["toy/008", "toy/010"]
        assert ids("confidence:>0.5 status:todo kitchen") == ["toy/010"]
        flt = Filter.parse("sort:confidence")
        state.set_view(flt, state.compute_view(flt))
        assert state.row == 0 and state.open_row() and state.store.get(state.current).id == "toy/008"
        assert state.step(1) and state.store.get(state.current).id == "toy/010"  # n walks the sorted queue
    finally:
        state.close()


@sync
async def test_typing_a_confidence_filter_and_a_bad_one(tmp_path):
    app = app_for(queue_corpus(tmp_path))
    async with app.run_test(size=SIZE) as pilot:
        st = app.state
        await press(pilot, "slash", *"confidence:<0.6", " ", *"sort:confidence", "enter")
        assert [st.store.get(i).id for i in st.view] == ["toy/008", "toy/010"]
        from annotator.widgets.queue_list import QueueList

        rows = app.screen.query_one(QueueList)
        assert "open the fridge door  ?0.30" in rows.render_line(0).text and "?0.55" in rows.render_line(1).text
        await press(pilot, "slash", "ctrl+u", *"confidence:low", "enter")
        assert st.message.startswith("filter not applied: confidence:low is not a comparison")
        await press(pilot, "escape", "q")


# --- suggestions on the fly (tage annotate --model) --------------------------------------------------------

def fake_layer(ins):
    """What a model might suggest for "put the red mug on the shelf" (the layer of with_suggestions)."""
    return with_suggestions(score=0.4).suggestions


async def wait_for(pilot, condition, what: str) -> None:
    import asyncio

    for _ in range(400):
        if condition():
            return
        await asyncio.sleep(0.01)
    raise AssertionError(f"timed out waiting for {what}")


@sync
async def test_a_model_suggests_in_the_background_and_the_screen_never_waits(tmp_path):
    import threading

    from annotator.suggester import Suggester

    corpus = make_corpus(tmp_path / "corpus", [annotated()])
    release, calls = threading.Event(), []

    def slow_model(ins):
        calls.append(ins.id)
        assert release.wait(10)
        return fake_layer(ins)

    app = AnnotatorApp(AnnotatorState.open(corpus, annotator="ann1"), suggester=Suggester(slow_model, "fake"))
    async with app.run_test(size=SIZE) as pilot:
        st = app.state
        await press(pilot, "enter")  # toy/000 has no suggestions: the model is asked, in a thread
        await wait_for(pilot, lambda: calls == ["toy/000"], "the model to be asked")
        assert "is suggesting" in st.message
        await press(pilot, "right", "t")  # the screen answers while the model works: an edit before it is done
        await press(pilot, *"Placing", "enter")
        assert [t.type for t in st.instruction.tasks] == ["Placing"] and st.instruction.suggestions is None
        release.set()
        await wait_for(pilot, lambda: st.instruction.suggestions is not None, "the suggestions")
        await press(pilot)
        assert st.instruction.suggestions.model.name == "toy-model" and "suggests" in st.message
        assert "suggested by toy-model" in app.screen.query_one(TaskTree).render_tree().plain
        await press(pilot, "u")  # undoing the edit made before they came keeps the suggestions
        assert st.instruction.tasks == () and st.instruction.suggestions is not None
        await press(pilot, "escape", "j", "j", "j", "j", "j", "enter")  # a done instruction: never asked
        await press(pilot, "escape", "k", "k", "k", "k", "k", "enter")  # toy/000 again: not asked twice
        assert calls == ["toy/000"]
        await press(pilot, "q")
    s = saved(corpus)["toy/000"]
    assert s.suggestions is not None and s.suggestions.score == 0.4 and s.tasks == ()


@sync
async def test_a_failing_model_says_so_and_the_annotator_goes_on(tmp_path):
    from annotator.suggester import Suggester

    def broken(ins):
        raise RuntimeError("CUDA out of memory")

    corpus = make_corpus(tmp_path / "corpus")
    app = AnnotatorApp(AnnotatorState.open(corpus, annotator="ann1"), suggester=Suggester(broken, "fake"))
    async with app.run_test(size=SIZE) as pilot:
        st = app.state
        await press(pilot, "enter")
        await wait_for(pilot, lambda: "no suggestions from fake" in st.message, "the failure")
        assert "CUDA out of memory" in st.message
        await press(pilot, "t", *"Placing", "enter", "q")
    assert saved(corpus)["toy/000"].tasks[0].type == "Placing"


def test_model_option_names_a_missing_folder_clearly(tmp_path):
    from tage_data.errors import TageError
    from annotator.suggester import check_model_dir

    with pytest.raises(TageError) as e:  # without the model extra: the extra's own message
        check_model_dir(tmp_path / "no-such-model")
    assert "not a model folder" in e.value.message or "tage[model]" in (e.value.fix or "")


DEMO_MODELS = [Path("/tmp/demo-h9/model/best"), Path("/tmp/quiet-enc/pt/test_demo_script_runs0/demo/model/best")]


@pytest.mark.slow
@pytest.mark.extra("model")
def test_a_trained_model_suggests_through_the_annotator(tmp_path):
    from annotator.suggester import Suggester, check_model_dir, model_suggest
    from _annotator_helpers import plain

    found = next((m for m in DEMO_MODELS if (m / "model.safetensors").is_file()), None)
    if found is None:
        pytest.skip("no trained demo model here")
    suggester = Suggester(model_suggest(check_model_dir(found)))
    ins = plain(0, "put the red mug on the shelf")
    layer = suggester(ins)
    assert layer.tasks and all(0 <= t.score <= 1 for t in layer.tasks)
    assert all(t.span.end < len(ins.tokens) for t in layer.tasks)
    folder = make_corpus(tmp_path / "corpus")
    state = AnnotatorState.open(folder, annotator="t")
    try:
        state.open_instruction(0)
        assert state.add_suggestions(0, layer) and state.pending
        assert state.accept_all_suggestions() and not state.pending
    finally:
        state.close()

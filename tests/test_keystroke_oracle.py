"""benchmarks/keystroke_oracle.py: the fewest default keys from an empty or a pre-annotated instruction to gold,
found and replayed through the annotator's state (issue 14). Hand-made instructions only."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

pytest.importorskip("textual")  # the oracle plays the instruction screen's actions and its pickers

from hypothesis import given, settings, strategies as st

from strategies import CLASSES, INV, bio_tags
from tage_data.inventory import DEFAULT_VOCABULARY
from tage_data.model import Argument, GroundingLayer, Instruction, Modifier, Span, Task
from tage_data.suggestions import (SuggestedArgument, SuggestedChunk, SuggestedTask, SuggestionLayer,
                                   SuggestionModel, as_suggestions, layer_score)

pytestmark = pytest.mark.extra("annotator")

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("keystroke_oracle", ROOT / "benchmarks" / "keystroke_oracle.py")
ko = importlib.util.module_from_spec(_spec)
sys.modules["keystroke_oracle"] = ko  # dataclasses look their module up there
_spec.loader.exec_module(ko)

MODEL = SuggestionModel(name="toy-model", sha256="0" * 64)


def gold_of(text: str, tasks: tuple, chunks: dict[int, str] | tuple = ()) -> Instruction:
    """A done instruction; ``chunks``: {token: class} (one-token chunks) or a whole tag tuple."""
    tokens = tuple(text.split())
    tags = chunks if isinstance(chunks, tuple) and chunks else tuple(
        f"B-{chunks[i]}" if i in dict(chunks) else "O" for i in range(len(tokens)))
    return Instruction(id="toy/1", text=text, tokens=tokens, tasks=tasks, split="test", status="done",
                       grounding=(GroundingLayer(vocabulary=DEFAULT_VOCABULARY, tags=tags),))


def s(a: int, b: int | None = None) -> Span:
    return Span(start=a, end=a if b is None else b)


# "open the vase": Opening on "open", its usual argument Container_portal on "vase", grounded as vase
OPEN_VASE = gold_of("open the vase", (Task(span=s(0), type="Opening", arguments=(Argument(span=s(2), type="Container_portal"),)),),
                    {2: "vase"})


def layer_of(tasks, chunks=()) -> SuggestionLayer:
    return SuggestionLayer(model=MODEL, score=layer_score(tasks, chunks) if (tasks or chunks) else 0.0,
                           vocabulary=DEFAULT_VOCABULARY, tasks=tuple(tasks), chunks=tuple(chunks))


def replays(starts, plans, golds) -> list:
    return ko.replay(starts, [p.keys for p in plans], golds)


# --- the key player is the instruction screen -----------------------------------------------------------

def test_keys_run_the_screens_actions_and_pickers_on_the_state():
    st_ = ko.scratch_state(ko.empty_start(OPEN_VASE))
    player = ko.KeyPlayer(st_)
    # t o enter: the task picker ranks Opening first for "o"; end: the last token; a enter: the usual argument
    player.play(["t", "o", "enter", "end", "a", "enter", "g", "v", "enter"])
    assert ko.differences(st_.instruction, OPEN_VASE) is None
    with pytest.raises(ko.OracleError, match="refused"):
        ko.KeyPlayer(ko.scratch_state(ko.empty_start(OPEN_VASE))).press("a")  # no task yet: the screen refuses
    with pytest.raises(ko.OracleError, match="not an instruction-screen key"):
        player.press("d")  # the oracle never plays d (done), left out of every count


def test_cheapest_query_is_the_pickers_own_ranking():
    names = ["Theme", "Goal", "Agent", "Area"]
    assert ko.cheapest_query(names, frozenset(), "Theme") == (("enter",), True)  # first already
    assert ko.cheapest_query(names, frozenset(), "Goal") == (("down", "enter"), True)  # as cheap as "g enter"
    # "a": Agent and Area start with it, the shorter name first; preferred names come first among equals
    assert ko.cheapest_query(names, frozenset(), "Area") == (("a", "enter"), True)
    # with Agent preferred, "a" lists Agent first; "r" is in Area only
    assert ko.cheapest_query(names, frozenset({"Agent"}), "Area") == (("r", "enter"), True)
    assert ko.cheapest_query(names, frozenset(), "Nothing") == (None, True)


# --- hand-computed counts -------------------------------------------------------------------------------

def test_empty_count_matches_the_hand_computed_minimum():
    # by hand: t o enter (3: Opening is the only task type starting with "o"; t enter would give Being_located),
    # end (1: the cursor goes 0 -> 2), a enter (2: Container_portal, Opening's usual argument, is listed first),
    # g v enter (3: vase is the only class starting with "v", g enter gives alarm_clock); t must be on token 0,
    # a and g on token 2, so no order does better: 9 keys
    plan = ko.plan_empty(OPEN_VASE)
    assert plan.cost == 9 and plan.exact and plan.floor == 9
    assert sorted(plan.keys) == sorted(("t", "o", "enter", "end", "a", "enter", "g", "v", "enter"))
    assert replays([ko.empty_start(OPEN_VASE)], [plan], [OPEN_VASE]) == [None]


def test_right_suggestions_take_one_key_and_a_wrong_type_six():
    right = as_suggestions(OPEN_VASE, MODEL, DEFAULT_VOCABULARY)
    result = ko.measure(OPEN_VASE, right)
    assert result.suggested.keys == ("A",) and result.accept_all_is_gold and result.suggested.exact
    # the argument suggested as Theme: A (1), down down to the argument's row (2; nothing is chosen after A),
    # e down enter (3: the current type is listed first, Opening's usual Container_portal next): 6 keys.
    # Cheaper ways do not exist: x and a re-added argument cost A + down down x + end a enter = 7, accepting the
    # task and the chunk with y and adding the argument 8.
    wrong = layer_of([SuggestedTask(span=s(0), type="Opening", score=0.9,
                                    arguments=(SuggestedArgument(span=s(2), type="Theme", score=0.4),))],
                     [SuggestedChunk(span=s(2), label="vase", score=0.9)])
    result = ko.measure(OPEN_VASE, wrong)
    assert result.suggested.cost == 6 and result.suggested.strategy == "accept_all" and not result.accept_all_is_gold
    assert result.suggested.keys[:3] == ("A", "down", "down") and result.suggested.keys[3] == "e"
    start = ko.empty_start(OPEN_VASE, wrong)
    assert replays([start], [result.suggested], [OPEN_VASE]) == [None]


def test_replay_reports_a_plan_that_does_not_reach_gold():
    right = ("t", "o", "enter", "end", "a", "enter", "g", "v", "enter")
    short = right[:-1] + ("escape",)  # the last picker cancelled: no grounding
    start = ko.empty_start(OPEN_VASE)
    assert ko.replay([start, start], [right, short], [OPEN_VASE, OPEN_VASE]) == [
        None, "tags O O O != gold O O B-vase"]
    assert "refused" in ko.replay([start], [("a", "enter")], [OPEN_VASE])[0]


def test_tasks_out_of_sentence_order_are_moved_after():
    gold = gold_of("go left then turn",
                   (Task(span=s(3), type="Rotation"), Task(span=s(0), type="Motion", arguments=(Argument(span=s(1), type="Goal"),))))
    plan = ko.plan_empty(gold)
    assert "left_square_bracket" in plan.keys and not plan.exact  # the move makes it a bound
    assert replays([ko.empty_start(gold)], [plan], [gold]) == [None]


def test_shared_arguments_and_modifiers_replay_to_gold():
    cup = s(3)
    gold = gold_of("pick up the cup and place it on the wooden table",
                   (Task(span=s(0, 1), type="Picking", arguments=(Argument(span=cup, type="Theme"),)),
                    Task(span=s(5), type="Placing", arguments=(
                        Argument(span=cup, type="Theme"),
                        Argument(span=s(8, 9), type="Goal", modifiers=(Modifier(span=s(8), type="isMaterial"),))))),
                   {3: "cup", 9: "table"})
    first_task = layer_of([SuggestedTask(span=s(0, 1), type="Picking", score=0.8,
                                         arguments=(SuggestedArgument(span=cup, type="Theme", score=0.8),))])
    result = ko.measure(gold, first_task)
    assert "r" in result.empty.keys  # the second Theme reuses the first one's span
    assert result.suggested.cost < result.empty.cost
    assert replays([ko.empty_start(gold), ko.empty_start(gold, first_task)], [result.empty, result.suggested],
                   [gold, gold]) == [None, None]


# --- property: every plan replays to gold ---------------------------------------------------------------

WORDS = st.sampled_from(["put", "the", "red", "mug", "on", "shelf", "go", "to", "kitchen", "and", "open", "it"])


def spans(n: int):
    return st.tuples(st.integers(0, n - 1), st.integers(0, 1)).map(lambda p: Span(start=p[0], end=min(n - 1, p[0] + p[1])))


@st.composite
def gold_tasks(draw, n: int) -> tuple:
    """One to three tasks of up to three arguments, a modifier now and then (as in the real corpora), in any
    order (a task before an earlier one is moved with [ at the end)."""
    tasks = []
    for _ in range(draw(st.integers(1, 3))):
        args = []
        for _ in range(draw(st.integers(0, 3))):
            mods = (Modifier(span=draw(spans(n)), type=draw(st.sampled_from(INV.modifier_types))),) \
                if draw(st.integers(0, 5)) == 0 else ()
            args.append(Argument(span=draw(spans(n)), type=draw(st.sampled_from(INV.argument_types)), modifiers=mods))
        tasks.append(Task(span=draw(spans(n)), type=draw(st.sampled_from(INV.task_types)), arguments=tuple(args)))
    if draw(st.integers(0, 3)):
        tasks.sort(key=lambda t: t.span.start)  # mostly in sentence order, as annotators write them
    return tuple(tasks)


@st.composite
def gold_and_suggestions(draw):
    """A gold instruction and its suggestions: gold's own elements, some missed, retyped, re-spanned or
    relabelled, plus wrong ones."""
    tokens = draw(st.lists(WORDS, min_size=1, max_size=7))
    n = len(tokens)
    gold = gold_of(" ".join(tokens), draw(gold_tasks(n)), draw(bio_tags(n)))
    layer = as_suggestions(gold, MODEL, DEFAULT_VOCABULARY, score=0.8)
    out_tasks = []
    for t in layer.tasks:
        if draw(st.integers(0, 5)) == 0:
            continue  # a task the model missed
        args = [a for a in t.arguments if draw(st.integers(0, 4))]  # arguments it missed
        args = [SuggestedArgument(span=draw(st.sampled_from([a.span, a.span, *spans_near(a.span, n)])),
                                  type=draw(st.sampled_from([a.type, a.type, *INV.argument_types[:3]])), score=0.5)
                for a in args]
        if draw(st.integers(0, 3)) == 0:
            args.append(SuggestedArgument(span=s(draw(st.integers(0, n - 1))), type="Theme", score=0.3))  # a wrong one
        out_tasks.append(SuggestedTask(span=t.span, type=draw(st.sampled_from([t.type, t.type, "Motion"])),
                                       score=0.7, arguments=tuple(args)))
    if draw(st.integers(0, 3)) == 0:
        out_tasks.append(SuggestedTask(span=s(draw(st.integers(0, n - 1))), type="Placing", score=0.2))  # extra
    chunks = [c for c in layer.chunks if draw(st.integers(0, 3))]
    chunks = [SuggestedChunk(span=c.span, label=draw(st.sampled_from([c.label, c.label, *CLASSES[:2]])), score=0.6)
              for c in chunks]
    return gold, layer_of(out_tasks, chunks)


def spans_near(span: Span, n: int) -> list[Span]:
    return [Span(start=max(0, span.start - 1), end=span.end), Span(start=span.start, end=min(n - 1, span.end + 1))]


def _check_replay(gold, layer, expansions):
    result = ko.measure(gold, layer, expansions=expansions, k=2)
    assert result.suggested.floor <= result.suggested.cost and result.empty.floor <= result.empty.cost
    assert result.suggested.cost <= result.empty.cost  # build is always a candidate
    assert replays([ko.empty_start(gold)], [result.empty], [gold]) == [None]
    assert replays([ko.empty_start(gold, layer)], [result.suggested], [gold]) == [None]
    if result.accept_all_is_gold:
        assert result.suggested.keys == ("A",)


@settings(max_examples=12, deadline=None)
@given(gold_and_suggestions())
def test_plans_for_generated_gold_and_perturbed_suggestions_replay_to_gold(case):
    _check_replay(*case, expansions=150)


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(gold_and_suggestions())
def test_plans_replay_to_gold_many_cases(case):
    _check_replay(*case, expansions=600)


# --- the keys the oracle plays are the keys the real app takes --------------------------------------------

def _pressed_in_the_app(tmp_path: Path, gold: Instruction, layer, keys) -> Instruction:
    """What the Textual app holds after enter (the queue opens the instruction) and ``keys``."""
    import asyncio

    from _annotator_helpers import press
    from annotator.app import AnnotatorApp
    from annotator.state import AnnotatorState
    from tage_data.corpus import write_corpus

    corpus = tmp_path / "corpus"
    write_corpus(corpus, [ko.empty_start(gold, layer)], name="toy")

    async def run() -> Instruction:
        app = AnnotatorApp(AnnotatorState.open(corpus, annotator="ann"))
        async with app.run_test(size=(110, 32)) as pilot:
            await press(pilot, "enter", *keys)
            got = app.state.instruction
            await press(pilot, "q")
        return got

    return asyncio.run(run())


def test_a_plan_does_the_same_in_the_real_app(tmp_path):
    """The oracle's plan pressed in the Textual app itself gives gold, as the oracle's replay does."""
    wrong = layer_of([SuggestedTask(span=s(0), type="Opening", score=0.9,
                                    arguments=(SuggestedArgument(span=s(2), type="Theme", score=0.4),))],
                     [SuggestedChunk(span=s(1), label="vase", score=0.9)])  # a wrong chunk too: x removes it
    plan = ko.measure(OPEN_VASE, wrong).suggested
    got = _pressed_in_the_app(tmp_path, OPEN_VASE, wrong, plan.keys)
    assert ko.differences(got, OPEN_VASE) is None, plan.keys


@pytest.mark.slow
def test_plans_with_every_kind_of_key_do_the_same_in_the_real_app(tmp_path):
    cup = s(2, 3)
    shared = gold_of("take the red cup and put it in the sink",
                     (Task(span=s(0), type="Picking", arguments=(
                         Argument(span=cup, type="Theme", modifiers=(Modifier(span=s(2), type="isColour"),)),)),
                      Task(span=s(5), type="Placing", arguments=(Argument(span=cup, type="Theme"),
                                                                   Argument(span=s(9), type="Goal")))),
                     {3: "cup", 9: "sink"})
    unsorted = gold_of("go left then turn", (Task(span=s(3), type="Rotation"), Task(span=s(0), type="Motion")))
    right = as_suggestions(shared, MODEL, DEFAULT_VOCABULARY)  # all right but the Goal's type and the sink
    placing = right.tasks[1]
    near = layer_of([right.tasks[0], SuggestedTask(span=placing.span, type=placing.type, score=0.9, arguments=(
        placing.arguments[0], SuggestedArgument(span=s(9), type="Source", score=0.4)))], right.chunks[:1])
    used = set()
    for n, (gold, layer) in enumerate([(shared, None), (shared, near), (unsorted, None)]):
        result = ko.measure(gold, layer)
        plan = result.suggested if layer is not None else result.empty
        used.update(plan.keys)
        got = _pressed_in_the_app(tmp_path / str(n), gold, layer, plan.keys)
        assert ko.differences(got, gold) is None, plan.keys
    assert {"t", "a", "r", "m", "g", "left_square_bracket"} <= used and used & {"y", "A"}, used


# --- the search's lower bound never overestimates -------------------------------------------------------

@st.composite
def small_cases(draw):
    gold, layer = draw(gold_and_suggestions())
    tokens = gold.tokens[:4]
    n = len(tokens)
    keep = tuple(sorted((t for t in gold.tasks[:2] if t.span.end < n), key=lambda t: t.span.start))
    tasks = tuple(t.model_copy(update={"arguments": tuple(a for a in t.arguments[:2] if a.span.end < n and all(
        m.span.end < n for m in a.modifiers))}) for t in keep) or (Task(span=s(0), type="Motion"),)
    small = gold_of(" ".join(tokens), tasks, ko.tags_of(gold)[:n])
    if not all(c.end < n for c in ko.chunks(ko.tags_of(gold))):
        small = gold_of(" ".join(tokens), tasks)
    fitting = [t for t in layer.tasks if t.span.end < n]
    fitting = [SuggestedTask(span=t.span, type=t.type, score=t.score, arguments=tuple(
        a for a in t.arguments if a.span.end < n)) for t in fitting]
    return small, layer_of(fitting, [c for c in layer.chunks if c.span.end < n])


@settings(max_examples=10, deadline=None)
@given(small_cases())
def test_astar_finds_what_uniform_cost_search_finds(case):
    """With the lower bound (A*) and without it (uniform-cost search over the same moves) the cheapest plan
    costs the same: the bound never overestimates, so "exact" plans are the cheapest of their moves."""
    gold, layer = case
    guided = ko.measure(gold, layer, expansions=20_000, k=2)
    blind = ko.measure(gold, layer, expansions=20_000, k=2, heuristic=False)
    assert guided.empty.exact and blind.empty.exact
    assert guided.empty.cost == blind.empty.cost
    if guided.suggested.exact and blind.suggested.exact:
        assert guided.suggested.cost == blind.suggested.cost


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(small_cases())
def test_astar_finds_what_uniform_cost_search_finds_many_cases(case):
    test_astar_finds_what_uniform_cost_search_finds.hypothesis.inner_test(case)


# --- cursor paths are the shortest key sequences --------------------------------------------------------

def test_cursor_paths_are_the_shortest_key_sequences():
    """Every cursor path the oracle uses is as short as a breadth-first search over the real keys finds
    (arrows, home/end, f with any typed text, down, enter), from three cursor positions to every token up to 4
    keys away."""
    gold = gold_of("put the red mug from the kitchen table on the top shelf of the cupboard", ())
    player = ko.KeyPlayer(ko.scratch_state(ko.empty_start(gold)))
    paths = ko.CursorKeys(player)
    st_ = player.state
    n = len(gold.tokens)
    alphabet = sorted({ch for i, tok in enumerate(gold.tokens) for ch in f"{i} {tok}"})

    def after(cursor: int, typed: tuple[str, ...] | None, key: str):
        """(cursor, picker keys so far or None) after ``key``; None when the key does nothing useful."""
        st_.cursor, st_.anchor, player.picker = cursor, None, None
        try:
            if typed is not None:
                player.play(("f", *typed))
            player.press(key)
        except ko.OracleError:
            return None
        if player.picker is not None:
            return st_.cursor, (*(typed or ()), key) if typed is not None else ()
        return st_.cursor, None

    for start in (0, 6, n - 1):
        dist = {(start, None): 0}
        frontier = [(start, None)]
        for depth in range(1, 5):
            nxt = []
            for cursor, typed in frontier:
                keys = ["down", "enter", *alphabet] if typed is not None else ["left", "right", "home", "end", "f"]
                for key in keys:
                    got = after(cursor, typed, key)
                    if got is not None and got not in dist:
                        dist[got] = depth
                        nxt.append(got)
            frontier = nxt
        for j in range(n):
            found = dist.get((j, None))
            if found is not None:
                assert len(paths.move(start, j)) == found, (start, j, paths.move(start, j))
            else:
                assert len(paths.move(start, j)) > 4

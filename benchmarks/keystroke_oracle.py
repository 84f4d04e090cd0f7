"""The keystroke oracle of issue 14: the fewest default keys that turn an instruction into its gold annotation.

For one gold instruction it plans the keys for

(a) the *empty* instruction (no tasks, no grounding, no suggestions), and
(b) the same instruction carrying a model's suggestion layer (``Instruction.suggestions``, as ``tage
    preannotate`` writes it),

until the task layer equals gold *in order* (tasks, their spans and types, their arguments and the arguments'
modifiers) and the grounding layer of the default vocabulary (``tage_data.inventory.DEFAULT_VOCABULARY``;
a missing layer counts as all ``O``) has gold's tags. Suggestions left open, the status, the annotator and the
other layers are not compared. Keys are counted from the moment the instruction screen is open until the
annotation equals gold: the ``enter`` that opens it and the final ``d`` are the same for (a) and (b) and are
left out.

**The keys.** Only the default bindings of ``annotator/keys.py`` (``instruction.*``) and the pickers' own keys:
cursor ``left``/``right``/``home``/``end``, their ``shift+`` forms to extend the selection, ``f``/``F`` + typed
letters + ``enter`` to jump (or extend) to a token; ``up``/``down`` in the task tree; ``t a r m g e`` + a picker,
``b``, ``x``, ``ctrl+g``, ``y``, ``A``, ``[``/``]``. In a picker a choice costs the typed characters, the ``down``
presses that move the highlight onto it and ``enter``. Every key is one key (a capital letter or ``shift+left``
included).

**Found and confirmed through the annotator itself.** Keys are played by :class:`KeyPlayer` on an
:class:`annotator.state.AnnotatorState`: each key runs the :class:`annotator.screens.instruction.InstructionScreen`
action it is bound to (the screen's own methods, so its choice lists, its "usual"/"current type" ordering and its
callbacks are the real ones), and a picker is the real :class:`annotator.screens.picker.PickerScreen` (not mounted)
ranked by its own matcher, :func:`annotator.fuzzy.rank`. The planner plays every candidate move on a scratch state
(an in-memory store, no journal); :func:`replay` then plays each finished plan from the opened instruction on a
real ``AnnotatorState.open`` of a corpus written to a temporary folder (store and journal on disk; a session of its
own for every instruction) and says where the result differs from gold. A difference is a bug of the oracle.

**What is searched (and where a figure is a bound, not a proven minimum).**

* *Pickers*: every query made of the target's own characters in order (a query that is not such a subsequence
  cannot match it), shortest first, each ranked by ``rank``, plus the ``down`` presses to reach the target;
  the search stops when no longer query can be cheaper, so a picker's cost is exact unless a query longer than
  ``MAX_QUERY`` would be needed (reported as not exact).
* *Cursor and selection*: exact shortest paths over the cursor keys (``left right home end``, ``f``+query jumps
  priced as above; their ``shift+``/``F`` forms for the extension). A selection is reached by moving to one end
  and extending to the other; that is optimal because a plain move drops the anchor, so the last plain move
  fixes it.
* *The plan*: an A* search over *macro moves*, each one complete edit with the keys that bring the cursor,
  the selection, the tree row and the grounding mode (``ctrl+g``) where it needs them: add a task (``t``), an
  argument (``a`` on the selection, or ``r`` on a span already used), a modifier (``m``), ground a chunk
  (``g``), accept a suggestion (``y``), retype (``e``), re-span (``b``), delete (``x`` on a tree row), remove
  a grounding chunk (``x`` with the cursor on it: in grounding mode, or with no tree row chosen). The order of
  the edits and every choice of endpoint, route and tree row are searched; the remaining cost is bounded from
  below by the edits' own keys (the context-free pickers priced exactly, the argument picker for the task's
  type), the cursor's walk (every token a selection still needs must be entered from another such token) and
  the tree rows still to reach, none of which overestimates (the tests compare A* with a plain uniform-cost
  search), so a plan that the search finishes is the cheapest of its move set (``Plan.exact``). Outside that
  set: tricks such as creating a wrong element to retype it, rejecting a suggestion only to shorten a walk
  through the tree, undo. A search that passes ``expansions`` nodes is finished by weighted A*: its plan is an
  upper bound and ``Plan.floor`` the proven lower bound where the exact search stopped.
* *Which suggestions to keep*, for (b): the minimum over strategies —
  ``build`` (ignore the suggestions: plan (a) replayed on the suggested instruction),
  ``accept_all`` (``A`` first, then fix: delete with ``x``, retype with ``e``, re-span with ``b``, add what is
  missing) and ``accept_some`` (accept the right ones, or nearly right ones then fixed, with ``y``; leave the rest).
  What to keep is an order-preserving matching of gold's tasks to the suggested ones and, per matched task, of a
  prefix of gold's arguments to suggested ones (arguments a person adds are appended, so only a prefix can be
  kept). The matchings are ranked by estimated costs (an edit-distance table keeping the ``alignments`` best)
  and those are searched exactly (plus "keep no task" for ``accept_some``); (b) is a bound where a matching
  ranked lower would have been cheaper. Grounding chunks are not matched in advance: each state offers ``g``
  for a missing gold chunk, ``y`` for a suggested one equal to it, and removal of a wrong one.
* *Gold tasks out of sentence order* (``t`` inserts a task in sentence order): the plan reaches gold with its
  tasks stably sorted by start, then moves them with ``[`` (a bound; none of the release's tasks need it).
"""

from __future__ import annotations

import ast
import contextlib
import functools
import heapq
import itertools
import tempfile
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from tage_data.extras import require
from tage_data.grounding import chunks
from tage_data.inventory import DEFAULT_VOCABULARY, Inventory, load_inventory
from tage_data.model import Instruction, Span, Status, Task
from tage_data import suggestions as suggested

require("annotator", "the keystroke oracle")  # the instruction screen and the picker are Textual screens

from annotator import edits  # noqa: E402
from annotator.fuzzy import rank  # noqa: E402
from annotator.keys import ACTIONS  # noqa: E402
from annotator.screens.instruction import InstructionScreen  # noqa: E402
from annotator.screens.picker import PickerScreen  # noqa: E402
from annotator.state import AnnotatorState  # noqa: E402

MAX_QUERY = 6  # longest picker query tried (a picker cost needing more is marked not exact)
EXPANSIONS = 4000  # search nodes before a plan is finished greedily
ALIGNMENTS = 3  # matchings of gold to the suggestions searched exactly, per strategy


class OracleError(RuntimeError):
    """A key the screen refused or cannot take in the state it was pressed in (a bug of the plan)."""


# --- what a key does: the instruction screen's own actions on a state ---------------------------------------

@dataclass
class OpenPicker:
    screen: PickerScreen  # the real picker (its choices sorted and its preferences set by its __init__)
    then: Callable[[str], None]
    query: str = ""
    highlight: int = 0

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.screen.choices]

    def shown(self) -> list[str]:
        """What the picker lists for the typed text, best first: its own ranking."""
        return _ranked(self.query, tuple(self.names), self.screen.prefer)


def _remembered(cache: dict, limit: int, key, make):
    """``cache[key]``, made by ``make()`` the first time (the planner asks the same things over and over); the
    cache is emptied when it holds ``limit`` answers."""
    hit = cache.get(key)
    if hit is None:
        if len(cache) >= limit:
            cache.clear()
        hit = cache[key] = make()
    return hit


_RANKED: dict[tuple, list[str]] = {}


def _ranked(query: str, names: tuple[str, ...], prefer: frozenset[str]) -> list[str]:
    """annotator.fuzzy.rank (never change the list it returns: it is shared)."""
    return _remembered(_RANKED, 500_000, (query, names, prefer), lambda: rank(query, list(names), prefer))


class _ScreenDouble:
    """The InstructionScreen's action methods, run on a state without a Textual app: ``_pick`` keeps the picker
    the action would push, ``refuse`` raises."""

    def __init__(self, state: AnnotatorState):
        self.state = state
        self.opened: OpenPicker | None = None

    def _pick(self, title: str, choices, then, guidelines: bool = True) -> None:
        self.opened = OpenPicker(_picker(title, tuple(choices), guidelines), then)

    def refuse(self, message: str, key: str) -> None:
        raise OracleError(f"{key!r} refused: {message}")


# the screen's own code for every key the oracle uses (its choice lists, orderings and callbacks)
for _name in ("action_move", "action_extend", "action_move_to", "action_extend_to", "action_element", "action_find",
              "action_task", "action_argument", "action_reuse", "action_modifier", "action_ground",
              "action_grounding_mode", "action_edit", "action_boundaries", "action_delete", "action_accept",
              "action_accept_all", "action_move_task", "_token", "_types", "_usual_arguments", "_phrase"):
    setattr(_ScreenDouble, _name, InstructionScreen.__dict__[_name])


_PICKERS: dict[tuple, PickerScreen] = {}


def _picker(title: str, choices: tuple, guidelines: bool) -> PickerScreen:
    """The PickerScreen the screen would push (one per title and choice list: it is only read, never shown)."""
    return _remembered(_PICKERS, 50_000, (title, choices, guidelines),
                       lambda: PickerScreen(title, list(choices), guidelines))


def _parse_action(action: str) -> tuple[str, tuple]:
    name, _, rest = action.partition("(")
    return name, (ast.literal_eval(f"({rest[:-1]},)") if rest else ())


#: key name -> (action, arguments) of the instruction screen's default bindings
SCREEN_KEYS: dict[str, tuple[str, tuple]] = {}
for _a in ACTIONS:
    if _a.id.startswith("instruction."):
        for _k in _a.keys.split(","):
            SCREEN_KEYS.setdefault(_k.strip(), _parse_action(_a.action))
SUPPORTED = {"move", "extend", "move_to", "extend_to", "element", "find", "task", "argument", "reuse", "modifier",
             "ground", "grounding_mode", "edit", "boundaries", "delete", "accept", "accept_all", "move_task"}


class KeyPlayer:
    """Plays keys on ``state`` as the instruction screen (with ``state``'s instruction open) and its pickers
    take them: a key of the screen runs its action; while a picker is open a character is typed into its
    filter, ``down``/``up`` move the highlight, ``enter`` chooses the highlighted entry of the list ranked for
    the typed text, ``escape`` closes it."""

    def __init__(self, state: AnnotatorState):
        self.state = state
        self.screen = _ScreenDouble(state)
        self.picker: OpenPicker | None = None

    def press(self, key: str) -> None:
        if self.picker is not None:
            self._picker_key(key)
            return
        if key not in SCREEN_KEYS or SCREEN_KEYS[key][0] not in SUPPORTED:
            raise OracleError(f"{key!r} is not an instruction-screen key the oracle plays")
        action, args = SCREEN_KEYS[key]
        getattr(self.screen, f"action_{action}")(*args)
        self._take_opened()

    def play(self, keys: Iterable[str]) -> None:
        for k in keys:
            self.press(k)

    def _take_opened(self) -> None:
        if self.screen.opened is not None:
            self.picker, self.screen.opened = self.screen.opened, None

    def _picker_key(self, key: str) -> None:
        p = self.picker
        if key == "escape":
            self.picker = None
        elif key in ("down", "up"):
            shown = p.shown()
            if shown:
                p.highlight = max(0, min(len(shown) - 1, p.highlight + (1 if key == "down" else -1)))
        elif key == "enter":
            shown = p.shown()
            if not shown:
                raise OracleError(f"enter in a picker where nothing matches {p.query!r}")
            self.picker = None
            p.then(shown[p.highlight])
            self._take_opened()  # a callback may open the next picker (r: span, then type)
        elif len(key) == 1:
            p.query += key
            p.highlight = 0  # the list is ranked anew and its first entry highlighted
        else:
            raise OracleError(f"{key!r} is not a key of the picker")

    def effect_of(self, name: str) -> tuple[int, int | None]:
        """(cursor, anchor) that choosing ``name`` in the open picker leaves, without choosing it (for pickers
        whose choice moves the cursor: f, F and the span of r)."""
        st, p = self.state, self.picker
        saved = (st.cursor, st.anchor)
        try:
            p.then(name)
            return st.cursor, st.anchor
        finally:
            st.cursor, st.anchor = saved
            self.screen.opened = None


# --- picker costs ---------------------------------------------------------------------------------------------

_QUERY_CACHE: dict[tuple, tuple[tuple[str, ...] | None, bool]] = {}


def cheapest_query(names: Sequence[str], prefer: frozenset[str], target: str,
                   max_len: int = MAX_QUERY) -> tuple[tuple[str, ...] | None, bool]:
    """The fewest picker keys (typed characters, ``down`` presses, ``enter``) that choose ``target`` among
    ``names`` ranked by :func:`annotator.fuzzy.rank`, and whether that is proven minimal (False only when a
    query longer than ``max_len`` might have been cheaper). (None, True) when ``target`` is not offered."""
    names = tuple(names)
    return _remembered(_QUERY_CACHE, 200_000, (names, prefer, target, max_len),
                       lambda: _cheapest_query(names, prefer, target, max_len))


def _cheapest_query(names: tuple[str, ...], prefer: frozenset[str], target: str,
                    max_len: int) -> tuple[tuple[str, ...] | None, bool]:
    if target not in names:
        return None, True

    def keys_for(query: str) -> tuple[str, ...] | None:
        shown = _ranked(query, names, prefer)
        return (*query, *("down",) * shown.index(target), "enter") if target in shown else None

    best, exact = keys_for(""), True
    low = target.lower()
    seen: set[str] = set()
    length = 1
    while True:
        if best is not None and length + 1 >= len(best):
            break  # a query this long costs at least as much as the best
        if length > len(low):
            break  # every query that can match the target was tried
        if length > max_len:
            exact = False
            break
        for pos in itertools.combinations(range(len(low)), length):
            q = "".join(low[p] for p in pos)
            if q in seen:
                continue
            seen.add(q)
            k = keys_for(q)
            if k is not None and (best is None or len(k) < len(best)):
                best = k
        length += 1
    return best, exact


# --- the scratch state the planner plays on ---------------------------------------------------------------

class _MemoryStore:
    """The part of CorpusStore the instruction screen's edits use, for one instruction in memory."""

    def __init__(self, ins: Instruction):
        self.items = [ins]

    def get(self, index: int) -> Instruction:
        return self.items[index]

    def put(self, index: int, ins: Instruction) -> None:
        self.items[index] = ins

    def __len__(self) -> int:
        return len(self.items)


class _NoJournal:
    path = Path("(oracle scratch: no journal)")

    def append(self, index: int, ins: Instruction, label: str) -> None:
        pass

    def close(self) -> None:
        pass


@functools.cache
def inventory() -> Inventory:
    return load_inventory()


@contextlib.contextmanager
def remembered_pending():
    """While planning, :func:`tage_data.suggestions.pending` remembers its answers: the tree's every up/down
    asks it, for the same few instructions again and again. It is a pure function of the task layer, the
    grounding layers and the suggestion layer, so the answers are the same; the replay runs without this."""
    original = suggested.pending
    memo: dict = {}

    def pending(ins):
        layer = ins.suggestions
        if layer is None:
            return []
        key = (id(ins.tasks), id(ins.grounding), id(layer))  # identity: hashing the layers costs more than asking
        hit = memo.get(key)
        if hit is None or hit[0] is not ins.tasks or hit[1] is not ins.grounding or hit[2] is not layer:
            if len(memo) > 100_000:
                memo.clear()
            hit = memo[key] = (ins.tasks, ins.grounding, layer, original(ins))
        return list(hit[3])

    suggested.pending = pending
    try:
        yield
    finally:
        suggested.pending = original


def scratch_state(ins: Instruction) -> AnnotatorState:
    st = AnnotatorState(store=_MemoryStore(ins), journal=_NoJournal(), annotator="oracle", inventory=inventory())
    st.view = range(1)
    st.open_instruction(0)
    return st


# --- what is compared -------------------------------------------------------------------------------------------

def tags_of(ins: Instruction, vocabulary: str = DEFAULT_VOCABULARY) -> tuple[str, ...]:
    layer = ins.layer(vocabulary)
    return layer.tags if layer is not None and len(layer.tags) == len(ins.tokens) else ("O",) * len(ins.tokens)


def annotation(ins: Instruction) -> tuple:
    """What must equal gold: the task layer in order and the default vocabulary's tags."""
    return ins.tasks, tags_of(ins)


def empty_start(gold: Instruction, layer: suggested.SuggestionLayer | None = None) -> Instruction:
    """The instruction as an annotator opens it: no tasks, no grounding, todo; with ``layer`` as its suggestions."""
    return gold.model_copy(update={"tasks": (), "grounding": (), "status": Status.todo, "suggestions": layer,
                                   "annotator": None, "updated_at": None, "notes": ()})


def differences(got: Instruction, gold: Instruction) -> str | None:
    """None when ``got`` holds gold's annotation, else what differs (for the mismatch report)."""
    out = []
    if got.tasks != gold.tasks:
        out.append(f"tasks {_tasks_text(got)} != gold {_tasks_text(gold)}")
    if tags_of(got) != tags_of(gold):
        out.append(f"tags {' '.join(tags_of(got))} != gold {' '.join(tags_of(gold))}")
    return "; ".join(out) or None


def _tasks_text(ins: Instruction) -> str:
    from tage_data.codecs.spanstring import write_span_string

    return repr(write_span_string(ins.tasks))


# --- cursor keys ----------------------------------------------------------------------------------------------

_ARROWS = ("left", "right", "home", "end")
_EXTEND = {"left": "shift+left", "right": "shift+right", "home": "shift+home", "end": "shift+end", "f": "F"}


class CursorKeys:
    """Shortest key paths of the token cursor between every two tokens (arrows, home/end, f-jumps), read
    off the real f picker at every cursor position."""

    def __init__(self, player: KeyPlayer):
        st = player.state
        n = len(st.instruction.tokens)
        self.n = n
        self.exact = True
        saved = (st.cursor, st.anchor)
        # plain arrow distances first: an f jump costs at least 3 keys, so it is only tried where arrows need 4+
        arrow = [self._arrow_dist(c) for c in range(n)]
        jumps: list[dict[int, tuple[str, ...]]] = [{} for _ in range(n)]
        for c in range(n):
            far = [j for j in range(n) if arrow[c][j] >= 4]
            if not far:
                continue
            st.cursor, st.anchor = c, None
            player.press("f")
            names = player.picker.names
            target = {player.effect_of(name)[0]: name for name in names}
            prefer = player.picker.screen.prefer
            player.picker = None
            for j in far:
                keys, exact = cheapest_query(names, prefer, target[j])
                self.exact &= exact
                if keys is not None:
                    jumps[c][j] = ("f", *keys)
        st.cursor, st.anchor = saved
        self.paths = [self._dijkstra(c, jumps) for c in range(n)]

    def _step(self, c: int, key: str) -> int:
        return {"left": max(c - 1, 0), "right": min(c + 1, self.n - 1), "home": 0, "end": self.n - 1}[key]

    def _arrow_dist(self, c: int) -> list[int]:
        dist = [-1] * self.n
        dist[c], frontier = 0, [c]
        while frontier:
            nxt = []
            for u in frontier:
                for k in _ARROWS:
                    v = self._step(u, k)
                    if dist[v] < 0:
                        dist[v] = dist[u] + 1
                        nxt.append(v)
            frontier = nxt
        return dist

    def _dijkstra(self, c: int, jumps) -> list[tuple[str, ...]]:
        best: dict[int, tuple[str, ...]] = {c: ()}
        heap = [(0, 0, c)]
        tie = itertools.count(1)
        done = set()
        while heap:
            d, _, u = heapq.heappop(heap)
            if u in done:
                continue
            done.add(u)
            edges = [((k,), self._step(u, k)) for k in _ARROWS] + [(keys, v) for v, keys in jumps[u].items()]
            for keys, v in edges:
                cand = best[u] + keys
                if v not in best or len(cand) < len(best[v]):
                    best[v] = cand
                    heapq.heappush(heap, (len(cand), next(tie), v))
        return [best[j] for j in range(self.n)]

    def move(self, c: int, j: int) -> tuple[str, ...]:
        return self.paths[c][j]

    def extend(self, c: int, j: int) -> tuple[str, ...]:
        """The same path with the selection growing: shift+ arrows, F instead of f (same picker, same query)."""
        return _extend_keys(self.paths[c][j])

    def select(self, c: int, span: Span, end_at: int) -> tuple[str, ...]:
        """Keys from cursor ``c`` (no anchor) to the selection ``span`` with the cursor ending on ``end_at``."""
        other = span.start if end_at == span.end else span.end
        if span.start == span.end:
            return self.move(c, span.start)
        return self.move(c, other) + self.extend(other, end_at)


def _extend_keys(keys: tuple[str, ...]) -> tuple[str, ...]:
    # an f jump is ("f", query..., "enter"): only its first key changes (to F); arrows become shift+arrows
    out, in_jump = [], False
    for k in keys:
        if in_jump:
            out.append(k)
            in_jump = k != "enter"
        elif k == "f":
            out.append("F")
            in_jump = True
        else:
            out.append(_EXTEND[k])
    return tuple(out)



# --- the search ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Pick:
    """Choose ``name`` in the open picker, with its cheapest query."""

    name: str


@dataclass(frozen=True)
class PickSpan:
    """Choose the entry of the open picker that selects ``span`` (the span picker of r)."""

    span: Span


@dataclass(eq=False)
class Node:
    ins: Instruction
    cursor: int
    element: int
    gmode: bool
    mirror: tuple  # ((task slot, (argument slots, ...)), ...): which planned element each task and argument is
    work: tuple | None = None  # Planner.work(self), once computed

    @property
    def key(self) -> tuple:
        return self.ins.tasks, self.ins.grounding, self.mirror, self.cursor, self.element, self.gmode


@dataclass
class Plan:
    keys: tuple[str, ...]
    strategy: str
    exact: bool  # optimal within the searched moves (see the module doc); False: a bound
    floor: int = 0  # a proven lower bound of the optimum within the searched moves (the cost when exact)
    steps: list[tuple[str, tuple[str, ...]]] = field(default_factory=list)  # (what, its keys)

    @property
    def cost(self) -> int:
        return len(self.keys)


@dataclass
class Alignment:
    """Which gold element each kept element becomes (``None``: deleted, for accept_all; not accepted, for
    accept_some)."""

    task: dict  # slot -> gold task index | None
    argument: dict  # slot -> (gold task, gold argument) | None
    from_suggestion: dict = field(default_factory=dict)  # gold task -> suggested task (accept_some)
    argument_from_suggestion: dict = field(default_factory=dict)  # (gold task, k) -> (suggested task, j)


def _est_select(span: Span) -> int:
    return 1 + min(span.end - span.start, 2)


_EST_PICK = 2  # a picker estimate for ranking matchings (the search prices the real one)


def _est_add_argument(a) -> int:
    return 1 + 1 + _EST_PICK + _est_select(a.span) + sum(1 + _EST_PICK + _est_select(m.span) for m in a.modifiers)


def _est_add_task(t) -> int:
    return 1 + _EST_PICK + _est_select(t.span) + sum(_est_add_argument(a) for a in t.arguments)


def _est_fix(cur, gold) -> int:
    return (cur.type != gold.type) * (2 + _EST_PICK) + (cur.span != gold.span) * (2 + _est_select(gold.span))


def _argument_matching(gold_args, cur_args, keep: int, drop: int) -> tuple[int, tuple]:
    """The cheapest order-preserving matching of a prefix of ``gold_args`` to ``cur_args`` (added arguments
    are appended): (estimated cost, ((gold k, current j), ...))."""
    @functools.cache
    def best(i: int, j: int) -> tuple[int, tuple]:
        rest = sum(drop for _ in cur_args[j:]) + sum(_est_add_argument(a) for a in gold_args[i:])
        out = (rest, ())
        if j < len(cur_args):
            c, pairs = best(i, j + 1)
            out = min(out, (c + drop, pairs))
            if i < len(gold_args) and gold_args[i].modifiers[:len(getattr(cur_args[j], "modifiers", ()))] == \
                    tuple(getattr(cur_args[j], "modifiers", ())):
                c, pairs = best(i + 1, j + 1)
                out = min(out, (c + keep + _est_fix(cur_args[j], gold_args[i]), ((i, j), *pairs)))
        return out

    return best(0, 0)


def alignments(gold_tasks, cur_tasks, mode: str, k: int = ALIGNMENTS) -> list[tuple[int, tuple, dict]]:
    """The ``k`` order-preserving matchings of gold tasks to ``cur_tasks`` (the tasks after A, for
    ``accept_all``; the suggested tasks, for ``accept_some``) with the lowest estimated cost, cheapest first:
    (cost, ((gold task, current task), ...), {gold task: ((gold argument, current argument), ...)}). For
    ``accept_some`` the matching that keeps nothing is always among them."""
    keep, drop, drop_task = (0, 2, 2) if mode == "accept_all" else (2, 0, 0)
    m, p = len(gold_tasks), len(cur_tasks)
    pairs: dict = {}
    for gi in range(m):
        for u in range(p):
            g, c = gold_tasks[gi], cur_tasks[u]
            cost, args = _argument_matching(tuple(g.arguments), tuple(c.arguments), keep, drop)
            pairs[gi, u] = (cost + _est_fix(c, g) + keep, args)
    add = [_est_add_task(t) for t in gold_tasks]
    # k best ways to match gold[i:] with cur[j:], as (cost, pairs); an edit-distance table holding k entries
    table: dict[tuple[int, int], list] = {(m, p): [(0, ())]}
    for i in range(m, -1, -1):
        for j in range(p, -1, -1):
            if (i, j) == (m, p):
                continue
            cands = []
            if i < m:
                cands += [(c + add[i], ps) for c, ps in table[i + 1, j]]
            if j < p:
                cands += [(c + drop_task, ps) for c, ps in table[i, j + 1]]
            if i < m and j < p:
                cands += [(c + pairs[i, j][0], ((i, j), *ps)) for c, ps in table[i + 1, j + 1]]
            best, seen = [], set()
            for c, ps in sorted(cands):
                if ps not in seen:
                    seen.add(ps)
                    best.append((c, ps))
                if len(best) == k:
                    break
            table[i, j] = best
    chosen = list(table[0, 0])
    if mode == "accept_some" and all(ps for _, ps in chosen):
        chosen.append((sum(add), ()))  # keep nothing: build, taking right chunks with y
    return [(c, ps, {g: pairs[g, u][1] for g, u in ps}) for c, ps in chosen]


_ARGUMENT_LB: dict[tuple[str, str], int] = {}  # (task type, argument type) -> keys of a and its picker


class Planner:
    """A* over macro moves from one start to gold (see the module doc). One per (instruction, start)."""

    def __init__(self, start: Instruction, gold: Instruction, cursor: CursorKeys | None = None, *,
                 expansions: int = EXPANSIONS, heuristic: bool = True):
        self.gold = gold
        self.expansions = expansions
        self.heuristic = heuristic  # False: plain uniform-cost search (the tests check that A* agrees with it)
        # t inserts tasks in sentence order: plan for gold's tasks stably sorted by start, reorder after
        self.goal_tasks = tuple(sorted(gold.tasks, key=lambda t: t.span.start))
        self.goal_tags = tags_of(gold)
        self.goal_chunks = chunks(self.goal_tags)
        self.state = scratch_state(start)
        self.player = KeyPlayer(self.state)
        self.cursor = cursor if cursor is not None else (CursorKeys(self.player) if start.tokens else None)
        self._lb_cache: dict = {}
        self._fixed_pickers = self._context_free_pickers() if start.tokens else {}
        # spans r could reuse: gold's used twice, and any the instruction has or may accept
        gold_spans = [a.span for t in gold.tasks for a in t.arguments]
        others = [a.span for t in start.tasks for a in t.arguments]
        if start.suggestions is not None:
            others += [a.span for t in start.suggestions.tasks for a in t.arguments]
        self.reusable = {x for x in gold_spans if gold_spans.count(x) > 1} | set(others)
        self.dist = [[len(k) for k in row] for row in self.cursor.paths] if self.cursor is not None else None

    def tour_bound(self, cursor: int, visit: set[int], jumps: dict[int, int]) -> int:
        """A lower bound of the cursor keys that reach every token of ``visit`` from ``cursor``: between two
        of them visited one after the other the cursor walks at least their shortest path, so each but the
        first costs at least the shortest path to it from another of them; a token of ``jumps`` (the end of a
        span r may reuse: r puts the cursor there) costs at most what ``jumps`` says (r's keys beyond those
        counted for the argument)."""
        pts = visit | {cursor}
        d = self.dist
        total = 0
        for p in pts:
            if p == cursor:
                continue
            best = min(d[u][p] for u in pts if u != p)
            total += min(best, jumps[p]) if p in jumps else best
        return total

    # -- playing -------------------------------------------------------------------------------------------

    def restore(self, node: Node) -> None:
        st = self.state
        st.store.put(0, node.ins)
        st.current = 0
        st.cursor, st.anchor, st.element, st.grounding_mode = node.cursor, None, node.element, node.gmode
        st.undo_stack.clear()
        st.redo_stack.clear()
        self.player.picker = None

    def open_node(self) -> Node:
        st = self.state
        return Node(st.instruction, st.cursor, st.element, st.grounding_mode, ())

    def _context_free_pickers(self) -> dict[str, tuple[tuple[str, ...], frozenset]]:
        """The t and g pickers and the m picker's list (names, preferred): the same in every state."""
        out = {}
        node = self.open_node()
        for key in ("t", "g"):
            self.restore(node)
            self.player.press(key)
            out[key] = (tuple(self.player.picker.names), self.player.picker.screen.prefer)
        p = PickerScreen("", self.player.screen._types("modifier"))
        out["m"] = (tuple(c.name for c in p.choices), p.prefer)
        self.restore(node)
        return out

    def argument_lb(self, task_types: Iterable[str], name: str, reusable: bool) -> int:
        """A lower bound of the keys of adding argument ``name`` to a task of one of ``task_types``: a and the
        a picker of such a task (read off the real picker), or 3 for r (r, a span, a type)."""
        best = 3 if reusable else 1 << 20
        for tt in task_types:
            if (tt, name) not in _ARGUMENT_LB:
                probe = Instruction(id="probe", text="probe", tokens=("probe",), tasks=(Task(span=Span(start=0, end=0), type=tt),))
                player = KeyPlayer(scratch_state(probe))
                player.state.element = 0  # the task chosen: a opens its argument picker
                player.press("a")
                keys, _ = cheapest_query(player.picker.names, player.picker.screen.prefer, name)
                _ARGUMENT_LB[tt, name] = 1 + (len(keys) if keys else 1)
            best = min(best, _ARGUMENT_LB[tt, name])
        return best

    def picker_lb(self, key: str, name: str) -> int:
        """The key plus the picker's cost for the context-free pickers; 2 (key, enter) for the others."""
        if key not in self._fixed_pickers:
            return 2
        if (key, name) not in self._lb_cache:
            keys, _ = cheapest_query(*self._fixed_pickers[key], name)
            self._lb_cache[key, name] = 1 + (len(keys) if keys else 1)
        return self._lb_cache[key, name]

    def execute(self, node: Node, steps: Sequence) -> tuple[tuple[str, ...], bool] | None:
        """Play ``steps`` from ``node`` on the scratch state: (keys pressed, pickers exact), or None when the
        screen refuses one of them or a picker does not offer the choice."""
        self.restore(node)
        keys: list[str] = []
        exact = True
        try:
            for step in steps:
                if isinstance(step, str):
                    self.player.press(step)
                    keys.append(step)
                    continue
                p = self.player.picker
                if p is None:
                    return None
                if isinstance(step, PickSpan):
                    want = (step.span.end, step.span.start)
                    name = next((n for n in p.names if self.player.effect_of(n) == want), None)
                    if name is None:
                        return None
                else:
                    name = step.name
                typed, ok = cheapest_query(p.names, p.screen.prefer, name)
                if typed is None:
                    return None
                exact &= ok
                self.player.play(typed)
                keys.extend(typed)
        except OracleError:
            return None
        if self.player.picker is not None:
            return None
        return tuple(keys), exact

    # -- what is left to do -----------------------------------------------------------------------------

    def task_target(self, slot) -> int | None:
        return slot[1] if slot[0] == "g" else self.align.task.get(slot)

    def argument_target(self, slot) -> tuple[int, int] | None:
        return (slot[1], slot[2]) if slot[0] == "g" else self.align.argument.get(slot)

    def work(self, node: Node) -> tuple[list[tuple], int]:
        """The edits available now (op tuples) and a lower bound of the keys of everything left."""
        if node.work is None:
            ops, lb = self._work(node)
            node.work = (ops, lb if self.heuristic else 0)
        return node.work

    def _work(self, node: Node) -> tuple[list[tuple], int]:
        ins, gold = node.ins, self.goal_tasks
        ops: list[tuple] = []
        lb = 0
        visit: set[int] = set()  # tokens the cursor must still reach (a selection's two ends, both)
        jumps: dict[int, int] = {}  # of those, the ends of spans an r may reuse: what landing there costs at least
        present: dict[int, int] = {}  # gold task -> its index in ins.tasks
        present_args: dict[int, set] = {}
        for ti, (tslot, aslots) in enumerate(node.mirror):
            gi = self.task_target(tslot)
            if gi is None:
                ops.append(("del", (ti,)))
                lb += 1
                continue
            present[gi] = ti
            cur, want = ins.tasks[ti], gold[gi]
            if cur.type != want.type:
                ops.append(("retype", (ti,), want.type))
                lb += 3  # e, a key away from the current type (listed first), enter
            if cur.span != want.span:
                ops.append(("respan", (ti,), want.span))
                lb += 1
                visit.update((want.span.start, want.span.end))
            have = present_args.setdefault(gi, set())
            for ai, aslot in enumerate(aslots):
                tk = self.argument_target(aslot)
                if tk is None:
                    ops.append(("del", (ti, ai)))
                    lb += 1
                    continue
                have.add(tk[1])
                a, wa = cur.arguments[ai], want.arguments[tk[1]]
                if a.type != wa.type:
                    ops.append(("retype", (ti, ai), wa.type))
                    lb += 3
                if a.span != wa.span:
                    ops.append(("respan", (ti, ai), wa.span))
                    lb += 1
                    visit.update((wa.span.start, wa.span.end))
                if len(a.modifiers) < len(wa.modifiers):
                    ops.append(("mod", (ti, ai), wa.modifiers[len(a.modifiers)]))
                for m in wa.modifiers[len(a.modifiers):]:
                    lb += self.picker_lb("m", m.type)
                    visit.update((m.span.start, m.span.end))
        pending = set(suggested.pending(ins)) if ins.suggestions is not None else set()
        for gi, want in enumerate(gold):
            have = present_args.get(gi, set())
            sourced_missing = False
            for k, wa in enumerate(want.arguments):
                if k in have:
                    continue
                for m in wa.modifiers:
                    lb += self.picker_lb("m", m.type)
                    visit.update((m.span.start, m.span.end))
                src = self.align.argument_from_suggestion.get((gi, k))
                if src is not None:
                    sourced_missing = True
                    ref = suggested.Ref(task=src[0], argument=src[1])
                    lb += 1 + self._suggested_fix_lb(ref, wa)
                    if ref in pending:
                        ops.append(("accept", ref, ("s", src[0]), ("s", src[0], src[1])))
                    if el_span(self.start_ins, ref) != wa.span:
                        visit.update((wa.span.start, wa.span.end))
                    continue
                types = {want.type} | ({ins.tasks[present[gi]].type} if gi in present else set())
                if gi not in present and gi in self.align.from_suggestion:
                    types.add(self.start_ins.suggestions.tasks[self.align.from_suggestion[gi]].type)
                counted = self.argument_lb(sorted(types), wa.type, wa.span in self.reusable)
                lb += counted
                if wa.span in self.reusable:
                    visit.add(wa.span.end)  # selected with a, or landed on by r: for r's 3 keys less what is counted
                    jumps[wa.span.end] = min(jumps.get(wa.span.end, 3), 3 - min(counted, 3))
                else:
                    visit.update((wa.span.start, wa.span.end))
                if gi in present and all(k2 in have for k2 in range(k)):
                    ops.append(("argument", present[gi], gi, k, wa))
            if gi in present:
                continue
            u = self.align.from_suggestion.get(gi)
            if u is not None:
                ref = suggested.Ref(task=u)
                lb += (0 if sourced_missing else 1) + self._suggested_fix_lb(ref, want)
                if ref in pending:
                    ops.append(("accept", ref, ("s", u), None))
                if el_span(self.start_ins, ref) != want.span:
                    visit.update((want.span.start, want.span.end))
            else:
                lb += self.picker_lb("t", want.type)
                ops.append(("task", gi, want))
                visit.update((want.span.start, want.span.end))
        # grounding: chunks are not matched in advance
        tags = tags_of(ins)
        have_chunks = set(chunks(tags))
        open_chunks = {}
        if ins.suggestions is not None:
            open_chunks = {(c.span.start, c.span.end, c.label): suggested.Ref(chunk=i)
                           for i, c in enumerate(ins.suggestions.chunks) if suggested.Ref(chunk=i) in pending}
        for c in self.goal_chunks:
            if c in have_chunks:
                continue
            ops.append(("ground", c))
            ref = open_chunks.get((c.start, c.end, c.label))
            if ref is not None:
                ops.append(("accept", ref, None, None))
            if ref is not None:
                lb += 1
            elif not self._cut_free(c, have_chunks):
                lb += self.picker_lb("g", c.label)
                visit.update((c.start, c.end))
        goal = set(self.goal_chunks)
        for c in have_chunks - goal:
            free = tuple(t for t in range(c.start, c.end + 1) if self.goal_tags[t] == "O")
            if free:  # else the gold chunks over it overwrite it
                ops.append(("unground", free))
                lb += 1
        if visit and self.cursor is not None:
            lb += self.tour_bound(node.cursor, visit, jumps)
        return ops, lb + self.tree_bound(node, ops, bool(pending))

    @staticmethod
    def tree_bound(node: Node, ops: list[tuple], accepts: bool) -> int:
        """A lower bound of the up/down keys still needed: every tree row or argument block an edit must start
        from is a region apart from the others (a task's row, each argument with its modifiers), and each
        up/down lands in one region; a task that only needs an argument added needs any of its rows. Only a
        delete (the parent, or the next row, is chosen after it) and an accept (the last row, once no
        suggestion is left) choose a row without a key, once each."""
        rows = edits.elements(node.ins)
        at = rows[node.element] if 0 <= node.element < len(rows) else None
        regions: set[tuple] = set()
        blocks: set[int] = set()
        free = 1 if accepts else 0
        for op in ops:
            kind = op[0]
            if kind in ("del", "retype", "respan", "mod"):
                path = op[1]
                regions.add(path[:2])
                free += kind == "del"
            elif kind == "argument":
                blocks.add(op[1])
        need = sum(1 for r in regions if at is None or at[:len(r)] != r or (len(r) == 1 and len(at) > 1))
        need += sum(1 for ti in blocks if (at is None or at[0] != ti) and not any(r[0] == ti for r in regions))
        return max(0, need - free)

    def _cut_free(self, c, have) -> bool:
        """Can gold chunk ``c`` come out of a longer chunk of its label ending where it ends, when a gold chunk
        ending just before ``c`` is written over that chunk's start (the rest after a cut starts anew)?"""
        return any(x.label == c.label and x.end == c.end and x.start < c.start
                   and any(g.end == c.start - 1 and g.end >= x.start for g in self.goal_chunks) for x in have)

    def _suggested_fix_lb(self, ref, want) -> int:
        el = suggested.element(self.start_ins, ref)
        return 3 * (el.type != want.type) + (el.span != want.span)

    # -- moves -------------------------------------------------------------------------------------------

    def _nav(self, element: int, rows: Iterable[int]) -> tuple[str, ...]:
        best = None
        for r in rows:
            keys = ("down",) * (r + 1) if element < 0 else ("down",) * (r - element) if r >= element else ("up",) * (element - r)
            if best is None or len(keys) < len(best):
                best = keys
        return best if best is not None else ()

    def _selections(self, node: Node, span: Span) -> list[tuple[str, ...]]:
        return [self.cursor.select(node.cursor, span, end) for end in sorted({span.start, span.end})]

    def moves(self, node: Node, op: tuple) -> list[tuple[str, tuple, tuple]]:
        """(what, steps, effect) ways of making edit ``op`` from ``node``."""
        ins = node.ins
        rows = edits.elements(ins)
        kind = op[0]
        out = []
        if kind == "task":
            _, gi, want = op
            for sel in self._selections(node, want.span):
                out.append((f"task {want.type} {want.span}", (*sel, "t", Pick(want.type)), ("add_task", ("g", gi))))
        elif kind == "argument":
            _, ti, gi, k, want = op
            nav = self._nav(node.element, [r for r, p in enumerate(rows) if p[0] == ti])
            what = f"argument {want.type} {want.span} of task {ti + 1}"
            for sel in self._selections(node, want.span):
                out.append((what, (*nav, *sel, "a", Pick(want.type)), ("add_argument", ("g", gi, k), ti)))
            if any(a.span == want.span for t in ins.tasks for a in t.arguments):
                out.append((what + " (reused span)", (*nav, "r", PickSpan(want.span), Pick(want.type)),
                            ("add_argument", ("g", gi, k), ti)))
        elif kind == "mod":
            _, (ti, ai), want = op
            nav = self._nav(node.element, [r for r, p in enumerate(rows) if p[:2] == (ti, ai)])
            for sel in self._selections(node, want.span):
                out.append((f"modifier {want.type} {want.span}", (*nav, *sel, "m", Pick(want.type)), ("none",)))
        elif kind == "retype":
            _, path, type_ = op
            nav = self._nav(node.element, [rows.index(path)])
            out.append((f"retype {path} to {type_}", (*nav, "e", Pick(type_)), ("none",)))
        elif kind == "respan":
            _, path, span = op
            nav = self._nav(node.element, [rows.index(path)])
            for sel in self._selections(node, span):
                out.append((f"re-span {path} to {span}", (*nav, *sel, "b"), ("none",)))
        elif kind == "del":
            _, path = op
            nav = self._nav(node.element, [rows.index(path)])
            out.append((f"delete {path}", (*(("ctrl+g",) if node.gmode else ()), *nav, "x"), ("del", path)))
        elif kind == "accept":
            _, ref, tslot, aslot = op
            refs = suggested.pending(ins)
            nav = self._nav(node.element, [len(rows) + refs.index(ref)])
            out.append((f"accept {_ref_text(ins, ref)}", (*nav, "y"), ("accept", ref, tslot, aslot)))
        elif kind == "ground":
            _, c = op
            for sel in self._selections(node, c.span):
                out.append((f"ground {c.start}-{c.end} {c.label}", (*sel, "g", Pick(c.label)), ("none",)))
        elif kind == "unground":
            _, free = op
            toggle = () if node.gmode or node.element < 0 else ("ctrl+g",)
            for t in free:
                out.append((f"remove the chunk at {t}", (*self.cursor.move(node.cursor, t), *toggle, "x"), ("none",)))
        return out

    def follow(self, node: Node, effect: tuple) -> Node | None:
        """The node after a move was played (the scratch state holds its result); None when the result
        breaks the plan (a task or argument out of gold's order, an accept that did something else)."""
        st = self.state
        ins = st.instruction
        mirror = [(t, list(a)) for t, a in node.mirror]
        path = st.element_path
        kind = effect[0]
        if kind == "add_task":
            mirror.insert(path[0], (effect[1], []))
        elif kind == "add_argument":
            if path is None or len(path) != 2 or path[0] != effect[2]:
                raise OracleError(f"an argument added to task {effect[2] + 1} selected {path}")
            mirror[path[0]][1].insert(path[1], effect[1])
        elif kind == "del":
            p = effect[1]
            if len(p) == 1:
                del mirror[p[0]]
            else:
                del mirror[p[0]][1][p[1]]
        elif kind == "accept":
            _, ref, tslot, aslot = effect
            if tslot is not None and not self._accepted(node.ins, ins, mirror, tslot, aslot):
                return None
        elif kind == "accept_all":
            mirror = [(("c", i), [("c", i, k) for k in range(len(t.arguments))]) for i, t in enumerate(ins.tasks)]
        shape = [len(a) for _, a in mirror]
        if shape != [len(t.arguments) for t in ins.tasks]:
            raise OracleError(f"planner lost track of the tree after {effect}: {shape} vs {ins.tasks}")
        if effect[0] != "accept_all" and not self._in_order(mirror):
            return None
        return Node(ins, st.cursor, st.element, st.grounding_mode, tuple((t, tuple(a)) for t, a in mirror))

    def _accepted(self, before: Instruction, after: Instruction, mirror: list, tslot, aslot) -> bool:
        """Put the slots of an accepted suggestion where the accept put the elements; False when the accept did
        anything but add that one task (with ``aslot``: that argument, and its task if it was not there)."""
        old, new = before.tasks, after.tasks
        if len(new) == len(old) + 1:
            i = next((i for i in range(len(old)) if old[i] != new[i]), len(old))
            if new[:i] != old[:i] or new[i + 1:] != old[i:] or any(t == tslot for t, _ in mirror):
                return False
            if len(new[i].arguments) != (0 if aslot is None else 1):
                return False
            mirror.insert(i, (tslot, [] if aslot is None else [aslot]))
            return True
        if len(new) != len(old) or aslot is None:
            return False
        changed = [i for i in range(len(old)) if old[i] != new[i]]
        if len(changed) != 1 or mirror[changed[0]][0] != tslot:
            return False
        ti = changed[0]
        oa, na = old[ti].arguments, new[ti].arguments
        if len(na) != len(oa) + 1 or (old[ti].span, old[ti].type) != (new[ti].span, new[ti].type):
            return False
        ai = next((i for i in range(len(oa)) if oa[i] != na[i]), len(oa))
        if na[:ai] != oa[:ai] or na[ai + 1:] != oa[ai:]:
            return False
        mirror[ti][1].insert(ai, aslot)
        return True

    def _in_order(self, mirror: list) -> bool:
        """Kept and added tasks in gold's order, and each task's arguments in gold's order."""
        order = [self.task_target(t) for t, _ in mirror]
        kept = [g for g in order if g is not None]
        if kept != sorted(kept) or len(set(kept)) != len(kept):
            return False
        for (t, args), g in zip(mirror, order):
            if g is None:
                continue
            ks = [tk[1] for tk in map(self.argument_target, args) if tk is not None]
            if ks != sorted(ks) or len(set(ks)) != len(ks) or any(self.argument_target(a)[0] != g
                                                                    for a in args if self.argument_target(a) is not None):
                return False
        return True

    def at_goal(self, node: Node) -> bool:
        return node.ins.tasks == self.goal_tasks and tags_of(node.ins) == self.goal_tags

    # -- search ----------------------------------------------------------------------------------------

    def search(self, start: Node, align: Alignment, start_ins: Instruction, bound: int | None = None,
               g0: int = 0):
        """The cheapest moves from ``start`` (reached with ``g0`` keys) to gold costing less than ``bound``:
        ((moves, exact, the node reached, floor) or None when none was found, floor): floor is a proven lower
        bound of the optimum (``bound`` when the whole space holds nothing cheaper). Exact A* first; past
        ``expansions`` nodes, weighted A* (f = g + w h; w = 1.5, 3, then 100 with ten times the nodes; with a
        ``bound``, only w = 2 on half the nodes) finds a plan that is only an upper bound, and the f where the
        exact search stopped is the lower bound."""
        self.align, self.start_ins = align, start_ins
        floor = None
        # without a bound a plan must come out (the greedy last resort); with one, a plan is in hand already
        tries = ((1, 1), (1.5, 1), (3, 1), (100, 10)) if bound is None else ((1, 1), (2, 0.5))
        for weight, share in tries:
            outcome, found = self._astar(start, bound, g0, weight, int(self.expansions * share))
            if weight == 1:
                if outcome == "none":
                    return None, bound  # the whole space was searched: nothing cheaper than the bound
                floor = self.last_floor if outcome == "cap" else None
            if outcome == "found":
                moves, exact, end = found
                if weight == 1:
                    floor = g0 + sum(len(k) for _, k in moves)
                return (moves, exact and weight == 1, end, floor), floor
        return None, floor

    def _astar(self, start: Node, bound: int | None, g0: int, weight: float, cap: int):
        tie = itertools.count()
        best = {start.key: g0}
        parent: dict = {start.key: None}
        nodes = {start.key: start}
        heap = [(g0 + weight * self.work(start)[1], -g0, next(tie), start.key)]
        expanded = 0
        while heap:
            _, g, _, key = heapq.heappop(heap)
            g = -g
            if g > best[key]:
                continue
            node = nodes[key]
            if self.at_goal(node):
                steps, exact, k = [], True, key
                while parent[k] is not None:
                    k, what, keys, ok = parent[k]
                    steps.append((what, keys))
                    exact &= ok
                return "found", (steps[::-1], exact, node)
            expanded += 1
            if expanded > cap:
                self.last_floor = g + self.work(node)[1]
                return "cap", None
            for op in self.work(node)[0]:
                for what, steps, effect in self.moves(node, op):
                    played = self.execute(node, steps)
                    if played is None:
                        continue
                    keys, ok = played
                    nxt = self.follow(node, effect)
                    if nxt is None:
                        continue
                    ng = g + len(keys)
                    lb = self.work(nxt)[1]
                    if bound is not None and ng + lb >= bound:
                        continue
                    if ng < best.get(nxt.key, 1 << 30):
                        best[nxt.key] = ng
                        parent[nxt.key] = (key, what, keys, ok)
                        nodes[nxt.key] = nxt
                        heapq.heappush(heap, (ng + weight * lb, -ng, next(tie), nxt.key))
        return "none", None

    def reorder(self, node: Node) -> tuple[list[tuple[str, tuple[str, ...]]], Node]:
        """Moves (``[``) that put the tasks of ``node`` (gold's, sorted by start) in gold's order."""
        steps = []
        for p, want in enumerate(self.gold.tasks):
            tasks = node.ins.tasks
            j = next(j for j in range(p, len(tasks)) if tasks[j] == want)
            if j == p:
                continue
            rows = edits.elements(node.ins)
            keys = (*self._nav(node.element, [rows.index((j,))]), *("left_square_bracket",) * (j - p))
            if self.execute(node, keys) is None:
                raise OracleError(f"cannot move task {j + 1} to {p + 1}")
            st = self.state
            node = Node(st.instruction, st.cursor, st.element, st.grounding_mode, node.mirror)
            steps.append((f"move task {j + 1} to {p + 1}", keys))
        return steps, node


def el_span(ins: Instruction, ref: suggested.Ref) -> Span:
    return suggested.element(ins, ref).span


def _ref_text(ins: Instruction, ref: suggested.Ref) -> str:
    el = suggested.element(ins, ref)
    what = f"chunk {el.label}" if ref.chunk is not None else ("argument " if ref.argument is not None else "task ") + el.type
    return f"suggested {what} {el.span.start}-{el.span.end}"


# --- the two measurements ---------------------------------------------------------------------------------

@dataclass
class Result:
    id: str
    empty: Plan  # (a)
    suggested: Plan | None  # (b); None without a suggestion layer
    accept_all_is_gold: bool = False  # A alone gives gold
    strategies: dict[str, int | None] = field(default_factory=dict)  # (b): the cheapest plan of each strategy

    def as_dict(self) -> dict:
        out = {"id": self.id, "keys_empty": self.empty.cost, "exact_empty": self.empty.exact,
               "plan_empty": " ".join(self.empty.keys)}
        if self.suggested is not None:
            out.update({"keys_suggested": self.suggested.cost, "exact_suggested": self.suggested.exact,
                        "strategy": self.suggested.strategy, "accept_all_is_gold": self.accept_all_is_gold,
                        "strategies": self.strategies, "plan_suggested": " ".join(self.suggested.keys)})
        return out


def _finish(planner: Planner, found, strategy: str, prefix=()) -> Plan:
    moves, exact, end, floor = found
    more, _ = planner.reorder(end)
    steps = [*prefix, *moves, *more]
    keys = tuple(k for _, ks in steps for k in ks)
    exact = exact and planner.cursor.exact and not more
    return Plan(keys, strategy, exact, len(keys) if exact else floor, steps)


def plan_empty(gold: Instruction, cursor: CursorKeys | None = None, *, expansions: int = EXPANSIONS,
               heuristic: bool = True) -> Plan:
    """(a): the keys that annotate ``gold`` from nothing."""
    start = empty_start(gold)
    if not gold.tokens:
        return Plan((), "build", True, 0)
    planner = Planner(start, gold, cursor, expansions=expansions, heuristic=heuristic)
    found, _ = planner.search(planner.open_node(), Alignment({}, {}), start)
    if found is None:
        raise OracleError(f"{gold.id}: no plan found from the empty instruction")
    return _finish(planner, found, "build")


def plan_suggested(gold: Instruction, layer: suggested.SuggestionLayer, empty: Plan | None = None,
                   cursor: CursorKeys | None = None, *, expansions: int = EXPANSIONS,
                   k: int = ALIGNMENTS, heuristic: bool = True) -> tuple[Plan, dict[str, int | None], bool]:
    """(b): the cheapest plan from ``gold``'s text carrying ``layer``, over the strategies of the module doc;
    with each strategy's cost and whether A alone gives gold. The plan's floor is the lowest floor of every
    search made (what no searched plan can beat); it is exact when that floor is its cost."""
    start = empty_start(gold, layer)
    if not gold.tokens:
        return Plan((), "build", True, 0), {"build": 0}, True
    planner = Planner(start, gold, cursor, expansions=expansions, heuristic=heuristic)
    empty = empty if empty is not None else plan_empty(gold, planner.cursor, expansions=expansions,
                                                       heuristic=heuristic)
    opened = planner.open_node()
    costs: dict[str, int | None] = {"build": None, "accept_all": None, "accept_some": None}
    best: Plan | None = None
    floors: list[int] = []

    def consider(found, floor, strategy: str, prefix=()) -> None:
        nonlocal best
        if floor is not None:
            floors.append(floor)
        if found is None:
            return
        plan = _finish(planner, found, strategy, prefix)
        costs[strategy] = plan.cost if costs[strategy] is None else min(costs[strategy], plan.cost)
        if best is None or plan.cost < best.cost:
            best = plan

    # build: (a)'s keys, played on the suggested instruction (suggestions only add rows after the elements)
    planner.restore(opened)
    try:
        planner.player.play(empty.keys)
        if planner.player.picker is None and annotation(planner.state.instruction) == annotation(gold):
            best = Plan(empty.keys, "build", empty.exact, empty.floor, empty.steps)
            costs["build"] = best.cost
            floors.append(empty.floor)
    except OracleError:
        pass
    accept_all_is_gold = False
    if suggested.pending(start):
        # accept_all: A, then fix what is wrong
        played = planner.execute(opened, ("A",))
        after = planner.follow(opened, ("accept_all",)) if played is not None else None
        if after is not None:
            accept_all_is_gold = annotation(after.ins) == annotation(gold)
            for _, match, arg_pairs in alignments(planner.goal_tasks, after.ins.tasks, "accept_all", k):
                align = _slot_alignment(after.ins.tasks, match, arg_pairs, "c")
                found, floor = planner.search(after, align, start, best.cost if best else None, g0=1)
                consider(found, floor, "accept_all", [("accept all suggestions", ("A",))])
        # accept_some: y on the right (or nearly right) suggestions, leave the others
        for _, match, arg_pairs in alignments(planner.goal_tasks, layer.tasks, "accept_some", k):
            align = Alignment({("s", u): g for g, u in match},
                              {("s", u, j): (g, gk) for g, u in match for gk, j in arg_pairs[g]},
                              {g: u for g, u in match},
                              {(g, gk): (u, j) for g, u in match for gk, j in arg_pairs[g]})
            found, floor = planner.search(opened, align, start, best.cost if best else None)
            consider(found, floor, "accept_some")
    if best is None:
        raise OracleError(f"{gold.id}: no plan found from the suggestions")
    best.floor = min([best.cost, *floors])
    best.exact = best.floor == best.cost
    return best, costs, accept_all_is_gold


def _slot_alignment(tasks, match, arg_pairs, prefix: str) -> Alignment:
    """Slots ``(prefix, i)`` / ``(prefix, i, k)`` of ``tasks`` mapped by a matching (unmatched: deleted)."""
    to_gold = {u: g for g, u in match}
    align = Alignment({}, {})
    for u, t in enumerate(tasks):
        g = to_gold.get(u)
        align.task[(prefix, u)] = g
        kept = {j: gk for gk, j in arg_pairs.get(g, ())} if g is not None else {}
        for j in range(len(t.arguments)):
            align.argument[(prefix, u, j)] = (g, kept[j]) if j in kept else None
    return align


def measure(gold: Instruction, layer: suggested.SuggestionLayer | None, *, expansions: int = EXPANSIONS,
            k: int = ALIGNMENTS, heuristic: bool = True) -> Result:
    """(a) and, with a layer, (b) for one gold instruction."""
    with remembered_pending():
        return _measure(gold, layer, expansions, k, heuristic)


def _measure(gold: Instruction, layer: suggested.SuggestionLayer | None, expansions: int, k: int,
             heuristic: bool) -> Result:
    cursor = CursorKeys(KeyPlayer(scratch_state(empty_start(gold)))) if gold.tokens else None
    empty = plan_empty(gold, cursor, expansions=expansions, heuristic=heuristic)
    if layer is None:
        return Result(gold.id, empty, None)
    plan, costs, alone = plan_suggested(gold, layer, empty, cursor, expansions=expansions, k=k, heuristic=heuristic)
    return Result(gold.id, empty, plan, alone, costs)


# --- replay through a real annotator session ------------------------------------------------------------

def replay(starts: Sequence[Instruction], plans: Sequence[Sequence[str]], golds: Sequence[Instruction]) -> list[str | None]:
    """Play each plan on its start instruction in a real annotator session (``AnnotatorState.open`` on a corpus
    of ``starts`` written to a temporary folder, its journal on disk), from the moment the instruction is
    opened; per instruction None when the result holds gold's annotation, else what differs. Every instruction
    gets a session of its own, as a fresh ``tage annotate`` would open it: what a plan leaves behind (grounding
    mode stays on from one instruction to the next) must not change the next one."""
    from tage_data.corpus import write_corpus

    from annotator.store import journal_path

    out: list[str | None] = []
    with tempfile.TemporaryDirectory(prefix="tage-keystrokes-") as tmp:
        corpus = Path(tmp) / "corpus"
        write_corpus(corpus, [s.model_copy(update={"id": f"{i:06d}/{s.id}"}) for i, s in enumerate(starts)],
                     name="keystroke-oracle", split_files=False)
        for i, (keys, gold) in enumerate(zip(plans, golds)):
            state = AnnotatorState.open(corpus, annotator="oracle")
            try:
                state.open_instruction(i)
                out.append(_play_and_compare(state, keys, gold))
            finally:
                state.close()
                journal_path(state.store.target).unlink(missing_ok=True)  # the next session starts clean
    return out


def _play_and_compare(state: AnnotatorState, keys: Sequence[str], gold: Instruction) -> str | None:
    player = KeyPlayer(state)
    try:
        player.play(keys)
    except OracleError as e:
        return f"key refused: {e}"
    if player.picker is not None:
        return "a picker is still open at the end"
    return differences(state.instruction, gold)

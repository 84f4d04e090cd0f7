"""Small invented corpora for the annotator tests (never sentences from the real corpora)."""

from __future__ import annotations

from pathlib import Path

from tage_data.corpus import read_instructions, write_corpus
from tage_data.model import Argument, GroundingLayer, Instruction, Span, Status, Task, tokenize

SENTENCES = [
    "put the red mug on the shelf",
    "go to the kitchen and open the fridge",
    "turn on the lamp near the sofa",
    "pick up the book and bring it to me",
    "find my blue umbrella",
]


def plain(i: int, text: str, **kw) -> Instruction:
    return Instruction(id=f"toy/{i:03d}", text=text, tokens=tokenize(text), split="train", **kw)


def make_corpus(folder: Path, extra: list[Instruction] = ()) -> Path:
    """Five unannotated instructions (plus ``extra``) as a canonical corpus folder."""
    items = [plain(i, t) for i, t in enumerate(SENTENCES)] + list(extra)
    write_corpus(folder, items, name="toy")
    return folder


def annotated(i: int = 9) -> Instruction:
    """A done instruction with two tasks sharing an argument and a grounding layer."""
    text = "pick up the cup and place it on the table"
    toks = tokenize(text)
    cup, table = Span(start=3, end=3), Span(start=9, end=9)
    return Instruction(id=f"toy/{i:03d}", text=text, tokens=toks, split="train", status=Status.done,
                       tasks=(Task(span=Span(start=0, end=1), type="Picking", arguments=(Argument(span=cup, type="Theme"),)),
                              Task(span=Span(start=5, end=5), type="Placing",
                                   arguments=(Argument(span=cup, type="Theme"), Argument(span=table, type="Goal")))),
                       grounding=(GroundingLayer(vocabulary="tage-release@1",
                                                 tags=tuple("B-cup" if k == 3 else "B-table" if k == 9 else "O"
                                                            for k in range(len(toks)))),))


def files_state(root: Path) -> dict[str, tuple[int, int, str]]:
    """Every file under ``root`` (but a session's lock file) with its mtime, size and sha256: what "writes
    nothing" is checked against."""
    import hashlib

    out = {}
    for p in sorted(Path(root).rglob("*")):
        if p.is_file() and not p.name.endswith(".lock"):
            st = p.stat()
            out[str(p.relative_to(root))] = (st.st_mtime_ns, st.st_size, hashlib.sha256(p.read_bytes()).hexdigest())
    return out


def saved(folder: Path) -> dict[str, Instruction]:
    return {i.id: i for i in read_instructions(folder)}


def sync(fn):
    """Run an async test with asyncio (no pytest async plugin needed)."""
    import asyncio
    import functools

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        return asyncio.run(fn(*args, **kwargs))

    return wrapper


async def settle(app, saves: bool = True) -> None:
    """Wait until every message queue in the app is empty three times in a row and the app's key router holds
    no key: all keys sent are handled.

    Handlers run in the test's event loop, so an empty queue everywhere means no key is waiting or
    half-handled. With ``saves``, a save running in its worker thread counts as work not done either. Much faster than ``pilot.press``'s wait-for-CPU-idle (two 20 ms sleeps per key)."""
    import asyncio

    quiet = 0
    router = getattr(app, "key_router", None)
    for _ in range(10000):
        await asyncio.sleep(0.0005)
        nodes = [app, *(n for screen in app.screen_stack for n in screen.walk_children(with_self=True))]
        # keys the app's router still holds (typed ahead of a screen) count as work not done
        busy = any(n.message_queue_size for n in nodes) or (router is not None and router.busy)
        busy = busy or (saves and getattr(getattr(app, "state", None), "saving", None) is not None)
        quiet = 0 if busy else quiet + 1
        if quiet >= 3:
            return
    raise TimeoutError("the app did not settle")


def key_event(key: str):
    """The Key event Textual's pilot would send for ``key`` (a key name or one character)."""
    from textual import events
    from textual.keys import _character_to_key

    if len(key) == 1:
        name = key if key.isalnum() else _character_to_key(key)
        return events.Key(name, key)
    return events.Key(key, "\r" if key == "enter" else None)


async def press(pilot, *keys: str, saves: bool = True) -> None:
    """Press keys one at a time, each handled completely before the next (like ``pilot.press``, faster);
    ``saves=False`` does not wait for a save the key started."""
    app = pilot.app
    for key in keys:
        ev = key_event(key)
        ev.set_sender(app)
        app._driver.send_message(ev)
        await settle(app, saves)


async def burst(pilot, *keys: str) -> None:
    """Send keys all at once, as a fast typist (or a paste of keys) does, then wait until all are handled."""
    app = pilot.app
    for key in keys:
        ev = key_event(key)
        ev.set_sender(app)
        app._driver.send_message(ev)
    await settle(app)


def with_suggestions(i: int = 7, text: str = "put the red mug on the shelf", score: float = 0.5) -> Instruction:
    """A todo instruction carrying a model's suggestions: a Placing task with two arguments (Theme 0.7, Goal
    ``score``) and a grounding chunk (shelf 0.9); the layer's confidence is the lowest of them."""
    from tage_data.suggestions import (SuggestedArgument, SuggestedChunk, SuggestedTask, SuggestionLayer,
                                       SuggestionModel, layer_score)

    tasks = (SuggestedTask(span=Span(start=0, end=0), type="Placing", score=0.9, arguments=(
        SuggestedArgument(span=Span(start=2, end=3), type="Theme", score=0.7),
        SuggestedArgument(span=Span(start=6, end=6), type="Goal", score=score))),)
    found = (SuggestedChunk(span=Span(start=6, end=6), label="shelf", score=0.9),)
    layer = SuggestionLayer(model=SuggestionModel(name="toy-model", sha256="0" * 64), score=layer_score(tasks, found),
                            vocabulary="tage-release@1", tasks=tasks, chunks=found)
    return plain(i, text, suggestions=layer)

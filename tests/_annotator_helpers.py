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

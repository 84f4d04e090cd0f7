"""Hypothesis strategies for valid instructions, shared by the codec property tests."""

from hypothesis import strategies as st

from tage_data.inventory import load_inventory, load_vocabulary
from tage_data.model import Argument, GroundingLayer, Instruction, Modifier, Span, Status, Task

INV = load_inventory()
VOCAB = load_vocabulary("tage-release@1")
CLASSES = sorted(VOCAB.class_names)
WORDS = st.text(alphabet="abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ'.", min_size=1, max_size=8)


def spans(n: int):
    return st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)).map(lambda p: Span(start=min(p), end=max(p)))


@st.composite
def tasks_for(draw, n: int):
    mods = st.builds(Modifier, span=spans(n), type=st.sampled_from(INV.modifier_types))
    arg = st.builds(Argument, span=spans(n), type=st.sampled_from(INV.argument_types),
                    modifiers=st.lists(mods, max_size=2).map(tuple))
    task = st.builds(Task, span=spans(n), type=st.sampled_from(INV.task_types),
                     arguments=st.lists(arg, max_size=4).map(tuple))
    return tuple(draw(st.lists(task, min_size=1, max_size=4)))


@st.composite
def bio_tags(draw, n: int):
    tags, i = ["O"] * n, 0
    while i < n:
        if draw(st.booleans()):
            length = draw(st.integers(1, min(3, n - i)))
            label = draw(st.sampled_from(CLASSES))
            for j in range(length):
                tags[i + j] = ("B-" if j == 0 else "I-") + label
            i += length
        i += 1
    return tuple(tags)


@st.composite
def instructions(draw, with_grounding: bool = True):
    tokens = tuple(draw(st.lists(WORDS, min_size=1, max_size=12)))
    n = len(tokens)
    grounding = (GroundingLayer(vocabulary=VOCAB.key, tags=draw(bio_tags(n))),) if with_grounding else ()
    return Instruction(
        id=draw(st.from_regex(r"[a-z]{1,6}/[0-9]{1,4}", fullmatch=True)),
        text=" ".join(tokens),
        tokens=tokens,
        tasks=draw(tasks_for(n)),
        grounding=grounding,
        split=draw(st.sampled_from([None, "train", "dev", "test"])),
        status=draw(st.sampled_from(list(Status))),
        notes=tuple(draw(st.lists(st.text(max_size=20), max_size=2))),
    )

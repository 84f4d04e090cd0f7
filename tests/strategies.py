"""Hypothesis strategies for valid instructions, shared by the codec property tests."""

from datetime import datetime, timedelta, timezone

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from tage_data.inventory import load_inventory, load_vocabulary
from tage_data.model import Argument, GroundingLayer, Instruction, Modifier, Provenance, Span, Status, Task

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


SETTINGS = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                             HealthCheck.too_slow])

# --- instructions with every field filled in some way ------------------------------------------------------

JSON_SCALAR = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6), st.text(max_size=8),
                        st.floats(allow_nan=False, allow_infinity=False))
JSON = st.recursive(JSON_SCALAR, lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                         st.dictionaries(st.text(max_size=5), inner, max_size=3)),
                    max_leaves=8)
ODD_WORDS = st.text(st.characters(blacklist_categories=("Cs", "Zs", "Zl", "Zp", "Cc")), min_size=1, max_size=6)


@st.composite
def layers(draw, n: int):
    """Grounding layers in other vocabularies too, and now and then one that is not well-formed BIO."""
    out = []
    for name in draw(st.lists(st.sampled_from(["coco@1", "alfred-objects@2", "tage-release@1"]), max_size=2)):
        tag = st.one_of(st.just("O"), st.sampled_from(["B-", "I-"]).flatmap(
            lambda h: st.sampled_from(["cup", "table", "sink"]).map(lambda c: h + c)))
        out.append(GroundingLayer(vocabulary=name, tags=tuple(draw(st.lists(tag, min_size=n, max_size=n)))))
    return out


@st.composite
def full_instructions(draw):
    base = draw(instructions(with_grounding=draw(st.booleans())))
    tokens = base.tokens
    if draw(st.booleans()):
        tokens = tuple(draw(st.lists(ODD_WORDS, min_size=len(tokens), max_size=len(tokens))))
    n = len(tokens)
    text = " ".join(tokens) if draw(st.booleans()) else draw(st.text(max_size=20))
    provenance = draw(st.one_of(st.none(), st.builds(
        Provenance, corpus=st.text(min_size=1, max_size=6), original_id=st.one_of(st.none(), st.text(max_size=6)),
        file=st.one_of(st.none(), st.text(max_size=6)), row=st.one_of(st.none(), st.integers(0, 10**6)),
        extra=st.dictionaries(st.text(max_size=6), JSON, max_size=4))))
    updated = draw(st.one_of(st.none(), st.datetimes(min_value=datetime(2000, 1, 1), max_value=datetime(2100, 1, 1),
                                                     timezones=st.sampled_from([None, timezone.utc,
                                                                                timezone(timedelta(hours=5, minutes=30))]))))
    return base.model_copy(update={
        "id": draw(st.one_of(st.just(base.id), st.text(min_size=1, max_size=8))),
        "tokens": tokens, "text": text, "grounding": (*base.grounding, *draw(layers(n))),
        "split": draw(st.sampled_from([None, "train", "valid_seen", "test"])), "provenance": provenance,
        "annotator": draw(st.one_of(st.none(), st.text(max_size=6))), "updated_at": updated,
        "tasks": base.tasks if draw(st.integers(0, 4)) else (),
    })


CORPORA = st.lists(full_instructions(), max_size=6).map(
    lambda xs: [x.model_copy(update={"id": f"{x.id}-{i}"}) for i, x in enumerate(xs)])  # unique ids


def by_split(xs):
    """Exports write one file per split, so order is kept within a split only."""
    out = {}
    for x in xs:
        out.setdefault(x.split, []).append(x)
    return out

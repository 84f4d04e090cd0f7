"""tage_data.text: one definition of "identical text" (identity_key), shared by the validator and the splitter,
so whatever `tage split` writes passes `tage validate`'s checks across instructions (TG801-TG804); and the
comma-separated option parsers."""

from __future__ import annotations

import tempfile
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tage_data.corpus import write_corpus
from tage_data.model import Instruction, Span, Status, Task
from tage_data.splitting import SplitOptions, parse_split_spec, split_corpus
from tage_data.splitting.features import normalised_words
from tage_data.errors import TageError
from tage_data.text import comma_list, identity_key, strict_comma_list
from tage_data.validator import validate_paths

CROSS = ("TG801", "TG802", "TG803", "TG804")
TYPES = ("Motion", "Picking", "Placing", "Rotation", "Bringing", "Opening")


def instruction(i: int, text: str, task_type: str) -> Instruction:
    """An annotated instruction whose annotation does not depend on how the text is punctuated (one task on
    the first token), so variants of one sentence are duplicates, never conflicts (TG802)."""
    tokens = tuple(text.split())
    return Instruction(id=f"p/{i:04d}", text=text, tokens=tokens, status=Status.done,
                       tasks=(Task(span=Span(start=0, end=0), type=task_type),))


def cross_findings(path: Path) -> Counter:
    return Counter(f.code for f in validate_paths([path]) if f.code in CROSS)


def split_and_validate(instructions: list[Instruction], folder: Path, seeds) -> list[tuple[int, Counter]]:
    """The TG80x findings of the input, and of `tage split`'s output for each seed."""
    src = folder / "in"
    write_corpus(src, instructions, name="variants")
    before = cross_findings(src)
    out = []
    for seed in seeds:
        dst = folder / f"out-{seed}"
        split_corpus(src, dst, SplitOptions(spec=parse_split_spec("0.6,0.1,0.3"), seed=seed))
        out.append((seed, cross_findings(dst)))
    return [(-1, before)] + out


def assert_split_adds_no_cross_finding(results) -> None:
    """A split may keep the duplicates the input holds (TG801, all in one split), but adds no leak or conflict."""
    (_, before), *after = results
    for seed, found in after:
        assert found["TG803"] == 0, f"seed {seed}: test input also in train/dev: {found}"
        assert found == before, f"seed {seed}: {found} after the split, {before} before"


# -- the measured bug: "pick-up the cup" / "pick up the cup" ------------------------------------------------

def test_split_output_has_no_leak_with_a_hyphen_variant(tmp_path):
    """32 instructions, two of them "pick-up the cup" and "pick up the cup": the validator called them the same
    input, the splitter did not, and the split failed validation with TG803 for 5 of 8 seeds."""
    texts = [f"go to the room number {n} and wait" for n in range(30)] + ["pick-up the cup", "pick up the cup"]
    instructions = [instruction(i, t, TYPES[i % len(TYPES)] if i < 30 else "Picking") for i, t in enumerate(texts)]
    assert_split_adds_no_cross_finding(split_and_validate(instructions, tmp_path, range(8)))


# -- the rule ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("a, b", [
    ("pick-up the cup", "pick up the cup"),
    ("Pick up the CUP.", "pick up the cup"),
    ("pick  up\tthe cup !", "pick up the cup"),
    ("don't drop it", "Dont drop it"),
    ("the robot’s arm", "the robots arm"),
    ("go to the kitchen_table", "go to the kitchen table"),
    ("ＧＯ ＨＯＭＥ", "go home"),  # full-width letters
    ("Straße", "STRASSE"),  # case folding, not lower()
    ("«open» the door…", "open the door"),
])
def test_same_text(a, b):
    assert identity_key(a) == identity_key(b)


@pytest.mark.parametrize("a, b", [
    ("pickup the cup", "pick up the cup"),  # a hyphen separates words; it does not join them
    ("go to room 1", "go to room 2"),
    ("naïve", "naive"),  # accents are kept
    ("turn left", "turn left twice"),
])
def test_different_text(a, b):
    assert identity_key(a) != identity_key(b)


def test_non_latin_words_keep_their_combining_marks():
    assert identity_key("हिन्दी, बोलो!") == "हिन्दी बोलो"


def test_the_splitters_words_are_the_keys_words():
    assert normalised_words(["Pick-up", "the", "cup.", "--"]) == ["pick", "up", "the", "cup"]
    assert normalised_words(["--", "..."]) == []


# -- the property: variants in punctuation, case and whitespace never leak ----------------------------------

BASES = ("pick up the red cup", "go to the kitchen", "put it on the table", "open the door", "turn left",
         "bring me the book", "don't drop the glass")
PUNCT = ("", ".", "!", "?", ",", "-", "--", "...", ";", ":", "'", '"', "(", ")", "–", "—", "_")


@st.composite
def variant(draw, base: str) -> str:
    """``base`` re-cased, re-spaced and re-punctuated: the same text under identity_key."""
    out = []
    for k, word in enumerate(base.split()):
        word = "".join(c.upper() if draw(st.booleans()) else c for c in word)
        if draw(st.integers(0, 3)) == 0:  # punctuation glued to the word, before or after
            word = draw(st.sampled_from(PUNCT)) + word + draw(st.sampled_from(PUNCT))
        sep = "" if k == 0 else draw(st.sampled_from([" ", "  ", "\t", " - ", "-", " , ", "_"]))
        out.append(sep + word)
    text = "".join(out) + draw(st.sampled_from(PUNCT))
    return draw(st.sampled_from(["", " ", "\n"])) + text


@st.composite
def variant_corpora(draw) -> list[Instruction]:
    n_filler = draw(st.integers(10, 30))
    items = [(f"go to the room number {n} and wait", TYPES[n % len(TYPES)]) for n in range(n_filler)]
    for b, base in enumerate(draw(st.lists(st.sampled_from(BASES), min_size=1, max_size=4, unique=True))):
        for _ in range(draw(st.integers(2, 4))):
            items.append((draw(variant(base)), TYPES[b]))
    order = draw(st.permutations(range(len(items))))
    return [instruction(i, items[j][0], items[j][1]) for i, j in enumerate(order)]


@settings(max_examples=25, deadline=None)
@given(st.data())
def test_variant_keys_equal_the_bases(data):
    base = data.draw(st.sampled_from(BASES))
    key = identity_key(data.draw(variant(base)))
    assert key == identity_key(base)
    assert identity_key(key) == key  # a key is its own key


@settings(max_examples=12, deadline=None)
@given(variant_corpora(), st.integers(0, 10_000))
def test_split_output_is_cross_check_clean_on_punctuation_variants(instructions, seed):
    with tempfile.TemporaryDirectory() as tmp:
        assert_split_adds_no_cross_finding(split_and_validate(instructions, Path(tmp), [seed, seed + 1]))


# -- comma-separated options -------------------------------------------------------------------------------

def test_comma_list_drops_blanks_and_repeats():
    assert comma_list(["a, b", "c,,a", " "]) == ("a", "b", "c")
    assert comma_list(None) == () and comma_list("") == ()


def test_strict_comma_list_keeps_positions_and_names_the_empty_item():
    assert strict_comma_list(" 0.6, 0.1 ,0.3", "--ratios") == ("0.6", "0.1", "0.3")
    assert strict_comma_list("a,a", "--names") == ("a", "a")  # repeats are the caller's to judge
    for value, item in [("0.6,,0.4", "item 2 of 3"), (",0.5", "item 1 of 2"), ("0.5,", "item 2 of 2")]:
        with pytest.raises(TageError) as e:
            strict_comma_list(value, "--ratios")
        assert item in e.value.message and "--ratios" in e.value.message and e.value.fix

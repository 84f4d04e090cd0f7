import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from strategies import CLASSES, INV
from tage_data.codecs.seq2seq import Seq2SeqArgument, Seq2SeqTask, parse_seq2seq, scan_seq2seq, write_seq2seq
from tage_data.errors import ParseError

phrases = st.lists(st.text(alphabet="abcdefghijklmnopqrstuvwxyzABC'.-", min_size=1, max_size=7), min_size=1, max_size=4).map(" ".join)
args = st.builds(Seq2SeqArgument, type=st.sampled_from([a.lower() for a in INV.argument_types]), phrase=phrases,
                 grounding=st.sampled_from(CLASSES + ["unk"]))
tasks = st.builds(Seq2SeqTask, type=st.sampled_from([t.lower() for t in INV.task_types]), phrase=phrases,
                  arguments=st.lists(args, max_size=4).map(tuple))
structures = st.lists(tasks, min_size=1, max_size=5).map(tuple)
# Whitespace is free around separators and inside phrases: the readers must not care.
spaces = st.text(alphabet=" \t", max_size=3)


@given(structures)
def test_round_trip(items):
    assert parse_seq2seq(write_seq2seq(items)) == items


@st.composite
def respaced(draw):
    """A well-formed string that is not in the canonical spacing: random whitespace around every separator."""
    items = draw(structures)
    text = write_seq2seq(items)
    for sep in (" ; ", " , ", " : "):
        parts = text.split(sep)
        text = parts[0] + "".join(draw(spaces) + sep.strip() + draw(spaces) + p for p in parts[1:])
    return items, draw(spaces) + text + draw(spaces)


@given(respaced())
def test_both_readers_read_every_well_formed_spacing_alike(case):
    items, text = case
    scan = scan_seq2seq(text)
    assert parse_seq2seq(text) == scan.tasks == items
    assert scan.issues == () and scan.unreadable == 0


texts = st.text(alphabet="abcT :,;_ \t", max_size=40) | st.text(max_size=30)


@settings(max_examples=300)
@given(texts)
def test_any_string_parses_or_raises_parse_error_with_position(text):
    try:
        parse_seq2seq(text)
    except ParseError as e:
        assert 0 <= e.position <= len(text)


@settings(max_examples=400)
@given(texts)
def test_tolerant_reader_never_raises_and_agrees_with_the_strict_one(text):
    scan = scan_seq2seq(text)  # never raises
    assert all(0 <= i.position <= len(text) for i in scan.issues)
    assert scan.unreadable == sum(not i.repairable for i in scan.issues)
    try:
        strict = parse_seq2seq(text)
    except ParseError as e:
        assert scan.issues and e.position == scan.issues[0].position  # the strict reader stops at the first
    else:
        assert scan.issues == () and scan.tasks == strict
    # Whatever is read tolerantly can be written again, and then read strictly the same.
    if scan.tasks and all(t.phrase for t in scan.tasks):
        assert parse_seq2seq(write_seq2seq(scan.tasks)) == scan.tasks


def test_release_example():
    text = ("picking : take , theme : my phone :cellphone ; placing : place , theme : my phone :cellphone , "
            "goal : bench :unk")
    parsed = parse_seq2seq(text)
    assert [t.type for t in parsed] == ["picking", "placing"]
    assert parsed[1].arguments[1] == Seq2SeqArgument("goal", "bench", "unk")
    assert write_seq2seq(parsed) == text


@pytest.mark.parametrize("text", ["; picking : take", "picking take", "picking : take , theme : cup",
                                  "picking : take , theme : :cup", "picking : take :x", "Picking : take", ""])
def test_malformed(text):
    with pytest.raises(ParseError):
        parse_seq2seq(text)


def test_tolerant_reader_keeps_what_it_can_and_counts_what_it_cannot():
    scan = scan_seq2seq("placing : put , theme : book :book , goal table :table , source : :unk")
    assert scan.tasks == (Seq2SeqTask("placing", "put", (Seq2SeqArgument("theme", "book", "book"),)),)
    assert scan.unreadable == 2 and [i.position for i in scan.issues] == [37, 65]
    # An unreadable task head: the task and each of its arguments are unread.
    bad = scan_seq2seq("placing put , theme : book :book ; motion : go")
    assert bad.tasks == (Seq2SeqTask("motion", "go"),) and bad.unreadable == 2
    # Empty pieces and mis-cased types are reported, but nothing is lost.
    odd = scan_seq2seq(" ; Placing : put , , theme : book :book")
    assert odd.tasks == (Seq2SeqTask("placing", "put", (Seq2SeqArgument("theme", "book", "book"),)),)
    assert odd.unreadable == 0 and len(odd.issues) == 3 and all(i.repairable for i in odd.issues)
    # An argument before any task cannot be read.
    assert scan_seq2seq(", theme : book :book").unreadable == 1


def test_writer_refuses_separator_tokens():
    with pytest.raises(ValueError):
        write_seq2seq([Seq2SeqTask("picking", "take , it")])

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from strategies import CLASSES, INV
from tage_data.codecs.seq2seq import Seq2SeqArgument, Seq2SeqTask, parse_seq2seq, write_seq2seq
from tage_data.errors import ParseError

phrases = st.lists(st.text(alphabet="abcdefghijklmnopqrstuvwxyz'.-", min_size=1, max_size=7), min_size=1, max_size=4).map(" ".join)
args = st.builds(Seq2SeqArgument, type=st.sampled_from([a.lower() for a in INV.argument_types]), phrase=phrases,
                 grounding=st.sampled_from(CLASSES + ["unk"]))
tasks = st.builds(Seq2SeqTask, type=st.sampled_from([t.lower() for t in INV.task_types]), phrase=phrases,
                  arguments=st.lists(args, max_size=4).map(tuple))


@given(st.lists(tasks, min_size=1, max_size=5).map(tuple))
def test_round_trip(items):
    assert parse_seq2seq(write_seq2seq(items)) == items


@settings(max_examples=300)
@given(st.text(alphabet="abc :,;_ ", max_size=40) | st.text(max_size=30))
def test_any_string_parses_or_raises_parse_error_with_position(text):
    try:
        parse_seq2seq(text)
    except ParseError as e:
        assert 0 <= e.position <= len(text)


def test_release_example():
    text = ("picking : take , theme : my phone :cellphone ; placing : place , theme : my phone :cellphone , "
            "goal : bench :unk")
    parsed = parse_seq2seq(text)
    assert [t.type for t in parsed] == ["picking", "placing"]
    assert parsed[1].arguments[1] == Seq2SeqArgument("goal", "bench", "unk")
    assert write_seq2seq(parsed) == text


@pytest.mark.parametrize("text", ["; picking : take", "picking take", "picking : take , theme : cup",
                                  "picking : take , theme : :cup", "picking : take :x"])
def test_malformed(text):
    with pytest.raises(ParseError):
        parse_seq2seq(text)


def test_writer_refuses_separator_tokens():
    with pytest.raises(ValueError):
        write_seq2seq([Seq2SeqTask("picking", "take , it")])

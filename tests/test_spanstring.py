import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from strategies import INV, tasks_for
from tage_data.codecs.spanstring import parse_span_string, repair_span_string, scan_span_string, write_span_string
from tage_data.errors import ParseError


@given(st.integers(1, 15).flatmap(tasks_for))
def test_round_trip(tasks):
    assert parse_span_string(write_span_string(tasks)) == tasks


@given(st.integers(1, 15).flatmap(tasks_for))
def test_canonical_form_is_a_fixed_point(tasks):
    text = write_span_string(tasks)
    assert write_span_string(parse_span_string(text)) == text
    assert scan_span_string(text).issues == []


@settings(max_examples=300)
@given(st.text(alphabet="0123456789 ;|-_abcXYZ\t", max_size=40) | st.text(max_size=30))
def test_any_string_parses_or_raises_parse_error_with_position(text):
    try:
        parse_span_string(text)
    except ParseError as e:
        assert 0 <= e.position <= len(text)
        assert e.text == text


def test_canonical_spacing():
    text = "0 0 Placing ;2 2 Theme;   7 7 Goal -4 4 Relation;13 13 coGoal|9 9 Motion ; 11 11 Goal"
    assert write_span_string(parse_span_string(text)) == (
        "0 0 Placing; 2 2 Theme; 7 7 Goal -4 4 Relation; 13 13 coGoal | 9 9 Motion; 11 11 Goal")


def codes(text: str) -> list[str]:
    return [i.code for i in scan_span_string(text, INV.argument_set).issues]


@pytest.mark.parametrize("text, code, repairable", [
    ("0 0 Motion ; 3 3 Goal - 6 6 PoseModifier", "TG101", True),
    ("0 0 Motion;  3 3 Goal", "TG102", True),
    (" 0 0 Motion; 3 3 Goal", "TG102", True),
    ("0 0 Picking; 10 11 Theme -- 10 10 isColor", "TG103", True),
    ("0 0 Picking;; 2 2 Theme", "TG104", True),
    ("0 0 Picking; 2 2 Theme;", "TG104", True),
    ("0 0 Picking; 2 Theme", "TG105", False),
    ("0 0 Picking; 2 2 Theme #", "TG106", False),
    ("0 0 Cutting; 2 2 Theme | 3 3 Picking 2 2 Theme", "TG107", True),
    ("0 0 Cutting; 3 2 Theme", "TG111", False),
])
def test_defects_are_found(text, code, repairable):
    issues = [i for i in scan_span_string(text, INV.argument_set).issues if i.code == code]
    assert issues, codes(text)
    assert issues[0].repairable is repairable
    if issues[0].severity == "error":
        with pytest.raises(ParseError):
            parse_span_string(text)


def test_missing_semicolon_is_not_repairable_before_a_non_argument_type():
    issues = scan_span_string("0 0 Cutting; 2 2 Theme 4 4 isColour", INV.argument_set).issues
    assert [i.code for i in issues] == ["TG107"] and not issues[0].repairable


def test_repair_gives_the_canonical_string():
    fixed, issues = repair_span_string("0 0 Picking; 10 11 Theme -- 10 10 isColour;  3 3 Source", INV.argument_set)
    assert fixed == "0 0 Picking; 10 11 Theme -10 10 isColour; 3 3 Source"
    assert {i.code for i in issues} == {"TG103", "TG102"}
    assert repair_span_string("0 0 Picking; 3 2 Theme", INV.argument_set) is None


def test_modifiers_attach_to_their_argument():
    (task,) = parse_span_string("0 0 Placing; 2 2 Theme; 7 7 Goal -4 4 Relation -5 5 isColour")
    assert task.arguments[1].type == "Goal"
    assert [m.type for m in task.arguments[1].modifiers] == ["Relation", "isColour"]
    assert task.arguments[0].modifiers == ()


def test_writer_refuses_unwritable_types():
    from tage_data.model import Span, Task

    with pytest.raises(ValueError):
        write_span_string([Task(span=Span(start=0, end=0), type="Two words")])


@pytest.mark.parametrize("text, digit", [("0 1 Picking; ٣ 4 Theme", "٣"), ("０ 1 Picking; 3 3 Theme", "０"),
                                         ("0 1 Picking; 3 3 Theme -2 ２ isColour", "２"), ("0 1 Picking; 3 ३ Theme", "३")])
def test_digits_other_than_ascii_are_an_error_at_their_position(text, digit):
    with pytest.raises(ParseError) as e:
        parse_span_string(text)
    assert e.value.position == text.index(digit)
    (issue,) = [i for i in scan_span_string(text).issues if i.position == text.index(digit)]
    assert issue.code == "TG106" and "digit" in issue.message and not issue.repairable
    assert repair_span_string(text, INV.argument_set) is None


@pytest.mark.parametrize("number", ["1000000", str(2**63), str(2**64), "9" * 5000])
def test_a_span_index_past_the_limit_is_an_error_not_an_overflow(number):
    from tage_data.model import MAX_SPAN_INDEX

    text = f"0 1 Picking; 3 {number} Theme"
    with pytest.raises(ParseError) as e:
        parse_span_string(text)
    assert e.value.position == text.index(number)
    result = scan_span_string(text)
    assert [i.code for i in result.issues] == ["TG112"] and f"{MAX_SPAN_INDEX:,}" in result.issues[0].message
    assert result.tasks()[0].arguments == ()  # the element is left out, as a reversed one is
    head = scan_span_string(f"0 {number} Picking; 3 3 Theme")
    assert head.tasks() == () and [i.code for i in head.issues] == ["TG112"]


def test_the_largest_allowed_index_still_reads():
    from tage_data.model import MAX_SPAN_INDEX

    (task,) = parse_span_string(f"0 1 Picking; 3 {MAX_SPAN_INDEX} Theme")
    assert task.arguments[0].span.end == MAX_SPAN_INDEX


@settings(max_examples=300)
@given(st.text(alphabet="0123456789٣０ ;|-_aXZ", max_size=30))
def test_scan_never_fails_on_strings_with_other_digits(text):
    result = scan_span_string(text)
    result.tasks()
    if any(not c.isascii() and c.isdigit() for c in text):
        assert result.errors

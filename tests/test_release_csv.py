from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from strategies import CLASSES, instructions
from tage_data.codecs.release_csv import CsvProblem, read_release_csv, write_release_csv
from tage_data.errors import InputError
from tage_data.grounding import tags_from_chunks
from tage_data.model import GroundingLayer, Status
from tage_data.release import analyse_row, instruction_to_row


@st.composite
def releasable(draw):
    """Instructions whose grounding layer is derived from argument groundings (what the CSV can carry)."""
    ins = draw(instructions(with_grounding=False))
    labels = st.sampled_from(CLASSES + ["unk"] * 3)
    items = [(a.span, draw(labels)) for t in ins.tasks for a in t.arguments]
    tags, conflicts = tags_from_chunks(len(ins.tokens), items)
    assume(not conflicts)
    return ins.model_copy(update={"grounding": (GroundingLayer(vocabulary="tage-release@1", tags=tags),)})


@settings(max_examples=80, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.filter_too_much])
@given(st.lists(releasable(), min_size=1, max_size=5))
def test_csv_round_trip(tmp_path_factory, items):
    path = tmp_path_factory.mktemp("csv") / "train.csv"
    write_release_csv(path, [instruction_to_row(i) for i in items])
    rows = list(read_release_csv(path))
    assert len(rows) == len(items)
    for row, ins in zip(rows, items):
        back = analyse_row(row, "train").instruction
        assert back.tokens == ins.tokens
        assert back.tasks == ins.tasks
        assert back.grounding == ins.grounding


def _write(tmp_path: Path, content: bytes) -> Path:
    p = tmp_path / "train.csv"
    p.write_bytes(content)
    return p


def test_header_problem(tmp_path):
    p = _write(tmp_path, b"text,spans\nhello,x\n")
    problems: list[CsvProblem] = []
    assert list(read_release_csv(p, problems)) == []
    assert [x.code for x in problems] == ["TG701"]
    with pytest.raises(InputError, match="header"):
        list(read_release_csv(p))


def test_field_count_and_line_numbers(tmp_path):
    p = _write(tmp_path, b'input,tage_output,seq2seq_output\ngo,0 0 Motion,"motion : go"\n'
                         b'"two\nlines",0 0 Motion,"motion : two"\nonly,two\nstop,0 0 Motion,motion : stop\n')
    problems: list[CsvProblem] = []
    rows = list(read_release_csv(p, problems))
    assert [(r.line, r.index) for r in rows] == [(2, 0), (3, 1), (6, 3)]
    assert [(x.code, x.line) for x in problems] == [("TG702", 5)]


def test_encoding_problem_names_the_line(tmp_path):
    p = _write(tmp_path, b"input,tage_output,seq2seq_output\ngo,0 0 Motion,motion : go\ncaf\xe9,0 0 Motion,motion : x\n")
    problems: list[CsvProblem] = []
    list(read_release_csv(p, problems))
    assert [(x.code, x.line) for x in problems] == [("TG703", 3)]


def test_unrepairable_row_is_kept_for_review(tmp_path):
    p = _write(tmp_path, b"input,tage_output,seq2seq_output\ngo to the door,0 0 Motion; 3 2 Goal,\"motion : go , goal : door :door\"\n")
    (row,) = read_release_csv(p)
    a = analyse_row(row, "train")
    assert a.instruction.status is Status.needs_review
    assert any(n.startswith("TG111") for n in a.instruction.notes)

from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from strategies import CLASSES, instructions
from tage_data.codecs.release_csv import CsvProblem, ReleaseRow, read_release_csv
from tage_data.errors import InputError
from tage_data.grounding import tags_from_chunks
from tage_data.converters.release import analyse_row, iter_release
from tage_data.exports.release import export_release, instruction_to_row
from tage_data.model import Argument, GroundingLayer, Instruction, Modifier, Span, Status, Task


@st.composite
def releasable(draw):
    """Instructions whose grounding layer is derived from argument groundings (what the CSV can carry)."""
    ins = draw(instructions(with_grounding=False))
    labels = st.sampled_from(CLASSES + ["unk"] * 3)
    items = [(a.span, draw(labels)) for t in ins.tasks for a in t.arguments]
    tags, conflicts = tags_from_chunks(len(ins.tokens), items)
    assume(not conflicts)
    return ins.model_copy(update={"grounding": (GroundingLayer(vocabulary="tage-release@1", tags=tags),)})


@settings(max_examples=80, suppress_health_check=[HealthCheck.filter_too_much])
@given(st.lists(releasable(), min_size=1, max_size=5))
def test_row_round_trip(items):
    """In memory: instruction -> the three release columns -> the importer's analysis -> the same instruction."""
    for index, ins in enumerate(items):
        row = ReleaseRow(Path("train.csv"), index + 2, index, *instruction_to_row(ins))
        back = analyse_row(row, "train")
        assert back.instruction.tokens == ins.tokens
        assert back.instruction.tasks == ins.tasks
        assert back.instruction.grounding == ins.grounding


def test_csv_file_round_trip(tmp_path):
    """Through a real file: quoting of commas, quotes and apostrophes in the CSV, and the split files."""
    release = tmp_path / "release"
    ins = Instruction(id="a", text='put the "red" cup, please', tokens=("put", "the", '"red"', "cup,", "please"),
                      tasks=(Task(span=Span(start=0, end=0), type="Placing", arguments=(
                          Argument(span=Span(start=2, end=2), type="Theme",
                                   modifiers=(Modifier(span=Span(start=2, end=2), type="isColour"),)),)),),
                      grounding=(GroundingLayer(vocabulary="tage-release@1", tags=("O", "O", "B-cup", "O", "O")),),
                      split="dev")
    other = Instruction(id="b", text="don't stop", tokens=("don't", "stop"), split="train",
                        tasks=(Task(span=Span(start=1, end=1), type="Motion"),),
                        grounding=(GroundingLayer(vocabulary="tage-release@1", tags=("O", "O")),))
    report = export_release([ins, other], release)
    assert dict(report.written) == {"dev": 1, "train": 1} and not report.skipped
    back = {a.instruction.split: a.instruction for a in iter_release(release)}
    for want in (ins, other):
        got = back[want.split]
        assert (got.tokens, got.tasks, got.grounding) == (want.tokens, want.tasks, want.grounding)


def test_export_skips_and_lists_what_a_row_cannot_hold(tmp_path):
    good = Instruction(id="g", text="put the cup", tokens=("put", "the", "cup"), split="train", tasks=(
        Task(span=Span(start=0, end=0), type="Placing", arguments=(Argument(span=Span(start=2, end=2), type="Theme"),)),))
    comma = good.model_copy(update={"id": "c", "text": "put the ,", "tokens": ("put", "the", ",")})
    outside = good.model_copy(update={"id": "o", "tasks": (Task(span=Span(start=0, end=4), type="Placing"),)})
    report = export_release([good, comma, outside], tmp_path)
    assert report.total == 1 and [i for i, _ in report.skipped] == ["c", "o"]
    assert "seq2seq" in report.skipped[0][1] and "outside" in report.skipped[1][1]
    assert len((tmp_path / "train.csv").read_text().splitlines()) == 2


def test_export_refuses_a_split_name_that_is_not_a_file_name(tmp_path):
    ins = Instruction(id="a", text="go", tokens=("go",), tasks=(Task(span=Span(start=0, end=0), type="Motion"),))
    ins = ins.model_copy(update={"split": "../evil"})  # the model refuses it; a copy is not validated
    with pytest.raises(InputError, match="cannot be a file name"):
        export_release([ins], tmp_path / "out")
    assert not (tmp_path / "evil.csv").exists() and not (tmp_path / "out").exists()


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


# --- the importer: the corpus, its repair log and its metadata in one swap ----------------------------------

def _small_release(tmp_path: Path) -> Path:
    folder = tmp_path / "rel"
    folder.mkdir(parents=True)
    (folder / "train.csv").write_text('input,tage_output,seq2seq_output\n'
                                      'go to the door,0 0 Motion;  3 3 Goal,"motion : go , goal : door :door"\n')
    return folder


def test_a_failure_writing_the_repair_log_leaves_the_output_as_it_was(tmp_path, monkeypatch):
    import json

    from tage_data import import_release

    release, out = _small_release(tmp_path), tmp_path / "out"

    def disk_full(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(json, "dumps", disk_full)  # the repair log is the only JSON the importer writes itself
    with pytest.raises(InputError, match="cannot write the output: disk full"):  # one message, no traceback
        import_release(release, out)
    assert not out.exists()  # not a corpus without its repairs.jsonl
    monkeypatch.undo()
    import_release(release, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert "repairs.jsonl" in before
    monkeypatch.setattr(json, "dumps", disk_full)
    with pytest.raises(InputError, match="disk full"):
        import_release(release, out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_the_manifest_says_what_the_recipe_says(tmp_path):
    from tage_data import import_release
    from tage_data.corpus import read_manifest
    from tage_data.recipes import load_recipe

    import_release(_small_release(tmp_path), tmp_path / "out")
    m, recipe = read_manifest(tmp_path / "out"), load_recipe("tage-release")
    assert (m.name, m.description, m.license, m.citation, m.homepage) == (
        recipe.name, recipe.description, recipe.license, recipe.citation, recipe.homepage)
    import_release(_small_release(tmp_path / "b"), tmp_path / "other", name="my-robot")
    m = read_manifest(tmp_path / "other")
    assert m.name == "my-robot" and m.license is None and m.citation is None  # not the tagE release's

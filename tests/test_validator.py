"""Each check the validator promises, on small inputs written here, through the library and the CLI."""

import json
from pathlib import Path

import pytest

from tage_data.corpus import write_corpus, write_jsonl
from tage_data.model import Argument, GroundingLayer, Instruction, Modifier, Span, Task
from tage_data.validator import validate_paths

HEADER = "input,tage_output,seq2seq_output\n"


def csv_file(tmp_path: Path, rows: list[str], name: str = "train.csv") -> Path:
    p = tmp_path / name
    p.write_text(HEADER + "".join(r + "\n" for r in rows), encoding="utf-8")
    return p


def found(*paths) -> list[tuple[str, int, str]]:
    return [(Path(f.file).name, f.line, f.code) for f in validate_paths(paths)]


def codes_of(*paths) -> set[str]:
    return {c for _, _, c in found(*paths)}


GOOD = 'pick up the cup,0 1 Picking; 3 3 Theme,"picking : pick up , theme : cup :cup"'


def test_clean_row_has_no_findings(tmp_path):
    assert found(csv_file(tmp_path, [GOOD])) == []


@pytest.mark.parametrize("row, code", [
    ('pick up the cup,0 1 Picking ; 3 3 Theme - 2 2 isColour,"picking : pick up , theme : cup :cup"', "TG101"),
    ('pick up the cup,0 1 Picking;  3 3 Theme,"picking : pick up , theme : cup :cup"', "TG102"),
    ('pick up the cup,0 1 Picking; 3 3 Theme -- 2 2 isColour,"picking : pick up , theme : cup :cup"', "TG103"),
    ('pick up the cup,0 1 Picking;; 3 3 Theme,"picking : pick up , theme : cup :cup"', "TG104"),
    ('pick up the cup,0 1 Picking; 3 Theme,"picking : pick up , theme : cup :cup"', "TG105"),
    ('pick up the cup,0 1 Picking 3 3 Theme,"picking : pick up , theme : cup :cup"', "TG107"),
    ('pick up the cup,0 1 Picking; 3 2 Theme,"picking : pick up , theme : cup :cup"', "TG111"),
    ('pick up the cup,0 1 Picking; 3 4 Theme,"picking : pick up , theme : cup :cup"', "TG112"),
    ('pick up the cup,0 1 Grabbing; 3 3 Theme,"grabbing : pick up , theme : cup :cup"', "TG201"),
    ('pick up the cup,0 1 picking; 3 3 theme,"picking : pick up , theme : cup :cup"', "TG202"),
    ('pick up the cup,0 1 Theme; 3 3 Picking,"theme : pick up , picking : cup :cup"', "TG203"),
    ('pick up the red cup,0 1 Picking; 3 4 Theme -3 3 isColor,"picking : pick up , theme : red cup :cup"', "TG204"),
    ('pick up the cup,0 1 Picking,"picking : pick up"', "TG301"),
    ('pick up the cup,0 1 Picking; 3 3 Theme | 0 1 Picking; 3 3 Theme,"picking : pick up , theme : cup :cup ; picking : pick up , theme : cup :cup"', "TG302"),
    ('pick up the cup,0 1 Picking; 3 3 Theme; 3 3 Theme,"picking : pick up , theme : cup :cup , theme : cup :cup"', "TG303"),
    ('pick up the cup and the mug,0 1 Picking; 3 3 Theme | 0 1 Picking; 6 6 Theme,"picking : pick up , theme : cup :cup ; picking : pick up , theme : mug :cup"', "TG304"),
    ('pick up the red cup,0 1 Picking; 3 4 Theme; 2 3 Source,"picking : pick up , theme : red cup :cup , source : the red :unk"', "TG305"),
    ('pick up the cup,0 1 Picking; 1 3 Theme,"picking : pick up , theme : up the cup :cup"', "TG306"),
    ('take the cup and put it down,0 0 Picking; 2 2 Theme; 3 4 Goal | 4 4 Placing; 2 2 Theme,"picking : take , theme : cup :cup , goal : and put :unk ; placing : put , theme : cup :cup"', "TG307"),
    ('pick up the cup,0 1 Picking; 3 3 Theme,"picking : pick up , theme : cup :cup ; placing : put"', "TG502"),
    ('pick up the cup,0 1 Picking; 3 3 Theme,"placing : pick up , theme : cup :cup"', "TG503"),
    ('pick up the cup,0 1 Picking; 3 3 Theme,"picking : pick up , theme : mug :cup"', "TG504"),
    ('pick up the cup,0 1 Picking; 3 3 Theme,"picking : pick up"', "TG505"),
    ('pick up the cup,0 1 Picking; 3 3 Theme,"picking : pick up , source : cup :cup"', "TG506"),
    ('pick up the cup,0 1 Picking; 3 3 Theme,"picking : pick up , theme : cup :chalice"', "TG507"),
    ('pick up the cup,0 1 Picking; 2 3 Theme; 3 3 Source,"picking : pick up , theme : the cup :cup , source : cup :table"', "TG508"),
    ('pick up the cup,0 1 Picking; 3 3 Theme,"; picking : pick up , theme : cup :cup"', "TG501"),
    ('pick up  the cup,0 1 Picking; 3 3 Theme,"picking : pick up , theme : cup :cup"', "TG602"),
])
def test_csv_row_checks(tmp_path, row, code):
    assert code in codes_of(csv_file(tmp_path, [row])), found(csv_file(tmp_path, [row]))


def test_csv_file_level_checks(tmp_path):
    bad_header = tmp_path / "a.csv"
    bad_header.write_text("input;tage_output\nx\n")
    assert codes_of(bad_header) == {"TG701"}
    fields = csv_file(tmp_path, [GOOD, "go,0 0 Motion"], "b.csv")
    assert ("b.csv", 3, "TG702") in found(fields)
    enc = tmp_path / "c.csv"
    enc.write_bytes(HEADER.encode() + b"caf\xe9 cup,0 0 Picking; 1 1 Theme,\"picking : caf\xe9 , theme : cup :cup\"\n")
    assert ("c.csv", 2, "TG703") in found(enc)


def test_across_rows_and_splits(tmp_path):
    train = csv_file(tmp_path, [GOOD, GOOD.replace("pick up the cup,", "Pick up the  cup,", 1),
                                'pick up the cup,0 1 Picking; 3 3 Source,"picking : pick up , source : cup :cup"'])
    test = csv_file(tmp_path, [GOOD], "test.csv")
    result = found(train, test)
    assert ("train.csv", 3, "TG801") in result
    assert ("train.csv", 4, "TG802") in result
    assert ("test.csv", 2, "TG803") in result


def ins(**kw) -> Instruction:
    base = dict(id="x/1", text="put the cup on the table", tokens=tuple("put the cup on the table".split()),
                tasks=(Task(span=Span(start=0, end=0), type="Placing", arguments=(
                    Argument(span=Span(start=2, end=2), type="Theme"),
                    Argument(span=Span(start=5, end=5), type="Goal",
                             modifiers=(Modifier(span=Span(start=3, end=3), type="Relation"),)))),),
                grounding=(GroundingLayer(vocabulary="tage-release@1", tags=("O", "O", "B-cup", "O", "O", "B-table")),))
    base.update(kw)
    return Instruction(**base)


def jsonl(tmp_path, items) -> Path:
    p = tmp_path / "c.jsonl"
    write_jsonl(p, items)
    return p


def test_clean_canonical_record(tmp_path):
    assert found(jsonl(tmp_path, [ins()])) == []


@pytest.mark.parametrize("change, code", [
    (dict(grounding=(GroundingLayer(vocabulary="tage-release@1", tags=("O", "O", "I-cup", "O", "O", "B-table")),)), "TG403"),
    (dict(grounding=(GroundingLayer(vocabulary="tage-release@1", tags=("O", "O", "B-chalice", "O", "O", "O")),)), "TG402"),
    (dict(grounding=(GroundingLayer(vocabulary="tage-release@1", tags=("O", "O", "cup", "O", "O", "O")),)), "TG401"),
    (dict(grounding=(GroundingLayer(vocabulary="tage-release@1", tags=("O", "O")),)), "TG404"),
    (dict(grounding=(GroundingLayer(vocabulary="no-such@1", tags=("O",) * 6),)), "TG405"),
    (dict(text="put the mug on the table"), "TG601"),
    (dict(tasks=(Task(span=Span(start=0, end=0), type="Placing", arguments=(
        Argument(span=Span(start=2, end=2), type="Theme", modifiers=(Modifier(span=Span(start=3, end=9), type="Relation"),)),)),)), "TG112"),
    (dict(tasks=(), status="done"), "TG603"),
])
def test_canonical_checks(tmp_path, change, code):
    assert code in codes_of(jsonl(tmp_path, [ins(**change)]))


def test_unreadable_canonical_record_and_duplicate_ids(tmp_path):
    p = jsonl(tmp_path, [ins(), ins()])
    p.write_text(p.read_text() + '{"id": "y", "text": 3}\n')
    result = found(p)
    assert ("c.jsonl", 2, "TG804") in result and ("c.jsonl", 3, "TG704") in result


def test_manifest_checksum(tmp_path):
    write_corpus(tmp_path / "c", [ins(split="train")], name="t")
    f = tmp_path / "c" / "train.jsonl"
    f.write_text(f.read_text().replace("put the cup", "put the cup"))  # same bytes: still fine
    assert codes_of(tmp_path / "c") == set()
    f.write_text(f.read_text() + "\n")
    assert codes_of(tmp_path / "c") == {"TG707"}  # edited outside tage: a warning, with its own code


def test_cli_json_output_and_exit_codes(tmp_path, tage):
    bad = csv_file(tmp_path, ['pick up the cup,0 1 Picking; 3 2 Theme,"picking : pick up , theme : cup :cup"'])
    r = tage("validate", bad, "--format", "json")
    assert r.code == 1
    rows = [json.loads(line) for line in r.out.splitlines()]
    assert rows and all({"file", "line", "code", "severity", "message"} <= row.keys() for row in rows)
    assert rows[0]["line"] == 2 and rows[0]["code"] == "TG111"
    good = csv_file(tmp_path, [GOOD], "dev.csv")
    assert tage("validate", good).code == 0
    r = tage("validate", tmp_path / "missing.csv")
    assert r.code == 2 and "no such file" in r.err and "Traceback" not in r.err
    r = tage("validate", good, "--select", "ZZ9")
    assert r.code == 2 and "no finding code" in r.err
    r = tage("validate", good, "--format", "xml")  # typer checks the choice and names the ones there are
    assert r.code == 2 and "'json'" in r.err and "Traceback" not in r.err
    r = tage("validate", good, "--select", "TG1,,TG2")  # blanks in a code list are harmless
    assert r.code == 0


def test_select_and_ignore(tmp_path, tage):
    p = csv_file(tmp_path, ['pick up the cup,0 1 Picking ;  3 3 Theme - 2 2 isColour,"picking : pick up , theme : cup :cup"'])
    r = tage("validate", p, "--format", "json", "--ignore", "TG102")
    assert {json.loads(x)["code"] for x in r.out.splitlines()} == {"TG101"}
    r = tage("validate", p, "--format", "json", "--select", "TG102")
    assert {json.loads(x)["code"] for x in r.out.splitlines()} == {"TG102"}


def test_vocabulary_given_as_a_file(tmp_path, tage):
    vocab = tmp_path / "kitchen.json"
    vocab.write_text(json.dumps({"name": "kitchen", "version": "2", "classes": [{"name": "mug", "lexicon": ["cup"]}]}))
    p = jsonl(tmp_path, [ins(grounding=(GroundingLayer(vocabulary="kitchen@2", tags=("O", "O", "B-mug", "O", "O", "O")),))])
    assert "TG405" in {json.loads(x)["code"] for x in tage("validate", p, "--format", "json").out.splitlines()}
    assert tage("validate", p, "--vocabulary", vocab).code == 0
    assert tage("validate", p, "--vocab", vocab).code == 0  # the short alias every command accepts
    vocab.write_text(json.dumps({"name": "kitchen", "version": "2", "classes": [{"name": "mug", "lexicon": "cup"}]}))
    r = tage("validate", p, "--vocabulary", vocab)
    assert r.code == 2 and "list of strings" in r.err


def test_leakage_counts_test_prefixed_splits_and_only_annotated_instructions(tmp_path):
    a = ins(id="a", split="tests_seen", status="done")
    b = ins(id="b", split="valid_seen", status="done")
    assert "TG803" in codes_of(jsonl(tmp_path, [a, b]))
    queue = [i.model_copy(update={"status": "todo"}) for i in (a, b)]
    assert codes_of(jsonl(tmp_path, queue)) == set()


def test_needs_review_with_a_reason_is_valid_without_tasks(tmp_path):
    """The guidelines: when unsure, mark needs review and say why (the annotator's `!` asks for the note)."""
    from tage_data.checks import check_instruction
    from tage_data.inventory import load_inventory
    from tage_data.model import Instruction, Status

    inv = load_inventory()
    bare = Instruction(id="a", text="go there", tokens=("go", "there"), status="needs_review")
    assert [f.code for f in check_instruction(bare, inv)] == ["TG603"]
    assert check_instruction(bare.model_copy(update={"notes": "is 'there' a goal?"}), inv) == []
    done = bare.model_copy(update={"status": Status.done, "notes": "a note does not make done valid"})
    assert [f.code for f in check_instruction(done, inv)] == ["TG603"]

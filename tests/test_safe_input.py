"""Hostile and broken input (issue 12, part A): names that become paths, manifests that point elsewhere, JSON of
the wrong type or with repeated keys, control characters, vocabulary files, BOMs and release-CSV quoting.

Each test here failed before its fix; the rule each one pins is said in its name."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from tage_data.codecs.release_csv import read_release_csv, write_release_csv
from tage_data.corpus import dump_instruction, write_corpus, write_jsonl
from tage_data.errors import InputError
from tage_data.findings import CODES, Finding
from tage_data.inventory import DEFAULT_VOCABULARY, load_vocabulary
from tage_data.jsonfile import duplicate_key, load_json
from tage_data.model import MAX_SPAN_INDEX, Argument, GroundingLayer, Instruction, Span, Task
from tage_data.names import check_file_name, is_safe_name, name_problem
from tage_data.resources import schemas_dir
from tage_data.validator import validate_paths

HEADER = "input,tage_output,seq2seq_output\n"
GOOD = 'pick up the cup,0 1 Picking; 3 3 Theme,"picking : pick up , theme : cup :cup"'
REVERSED = 'take the mug,0 0 Picking; 2 1 Theme,"picking : take , theme : mug :cup"'  # TG111, to see a row was read


def findings(*paths) -> list[Finding]:
    return list(validate_paths(paths))


def found(*paths) -> list[tuple[str, int, str]]:
    return [(Path(f.file).name, f.line, f.code) for f in findings(*paths)]


def ins(**kw) -> Instruction:
    base = dict(id="x/1", text="put the cup on the table", tokens=tuple("put the cup on the table".split()),
                tasks=(Task(span=Span(start=0, end=0), type="Placing", arguments=(
                    Argument(span=Span(start=2, end=2), type="Theme"), Argument(span=Span(start=5, end=5), type="Goal"))),),
                grounding=(GroundingLayer(vocabulary=DEFAULT_VOCABULARY, tags=("O", "O", "B-cup", "O", "O", "B-table")),))
    base.update(kw)
    return Instruction(**base)


def line_of(**kw) -> str:
    """One canonical line, edited as JSON (the model cannot build the bad values these tests need)."""
    return dump_instruction(ins(**kw))


# --- one rule for names that become paths -------------------------------------------------------------------

UNSAFE = ["../../X", "../train", "/tmp/abs", "C:\\corpus\\train", "a/b", "a\\b", "", ".", "..", ".hidden",
          "a\x00b", "tr ain", "trαin", "-rf", "_x", "a..b", "train.", "CON", "nul.txt", "x" * 101]
SAFE = ["train", "dev", "test", "valid_seen", "tests-unseen", "v1.2", "0", "A" * 100]


@pytest.mark.parametrize("name", UNSAFE)
def test_unsafe_names_are_refused_with_a_reason(name):
    assert not is_safe_name(name) and name_problem(name)
    with pytest.raises(InputError) as e:
        check_file_name(name, "split name")
    assert "cannot be a file name" in e.value.message and e.value.fix


@pytest.mark.parametrize("name", SAFE)
def test_plain_names_are_safe(name):
    assert name_problem(name) is None and check_file_name(name) == name


@pytest.mark.parametrize("split", ["../../X", "/tmp/abs/train", "a/b", ""])
def test_the_data_model_cannot_hold_an_unsafe_split(split):
    with pytest.raises(ValidationError, match="cannot be a file name"):
        ins(split=split)
    with pytest.raises(ValidationError, match="split"):
        Instruction.model_validate_json(line_of().replace('"id"', f'"split":{json.dumps(split)},"id"', 1))
    assert ins(split="valid_seen").split == "valid_seen"


def test_validator_reports_an_unsafe_split_with_file_and_line(tmp_path):
    p = tmp_path / "c.jsonl"
    bad = line_of(split="train").replace('"split":"train"', '"split":"../../X"')
    p.write_text(line_of(id="a") + "\n" + bad + "\n", encoding="utf-8")
    got = findings(p)
    assert [(Path(f.file).name, f.line, f.code) for f in got] == [("c.jsonl", 2, "TG709")]
    assert "../../X" in got[0].message and got[0].fix


def test_a_release_csv_whose_name_cannot_be_a_split_is_a_finding_not_a_crash(tmp_path):
    p = tmp_path / "my data.csv"
    p.write_text(HEADER + GOOD + "\n" + REVERSED + "\n", encoding="utf-8")
    got = found(p)
    assert {("my data.csv", 1, "TG709"), ("my data.csv", 3, "TG111")} <= set(got)
    assert not [f for f in got if f[1] == 2]  # the good row is clean


# --- manifests ----------------------------------------------------------------------------------------------

def corpus(tmp_path: Path) -> Path:
    folder = tmp_path / "c"
    write_corpus(folder, [ins(id="a", split="train"), ins(id="b", text="put the cup on the shelf", split="train",
                                                        tokens=tuple("put the cup on the shelf".split()))], name="c")
    return folder


def edit_manifest(folder: Path, change) -> None:
    m = json.loads((folder / "manifest.json").read_text())
    change(m)
    (folder / "manifest.json").write_text(json.dumps(m, indent=2))


@pytest.mark.parametrize("entry", ["../../secret.jsonl", "ABSOLUTE", "sub/../../secret.jsonl"])
def test_a_manifest_entry_outside_the_folder_is_refused_and_never_read(tmp_path, entry):
    secret = tmp_path / "secret.jsonl"
    secret.write_text("root:x:0:0:TOP-SECRET\n")
    folder = tmp_path / "deep" / "er"
    folder.parent.mkdir()
    write_corpus(folder, [ins(split="train")], name="c")
    path = str(secret) if entry == "ABSOLUTE" else entry
    edit_manifest(folder, lambda m: m["files"].append({"path": path, "sha256": "0" * 64, "instructions": 1}))
    got = findings(folder)
    assert [(Path(f.file).name, f.code) for f in got] == [("manifest.json", "TG709")]
    assert got[0].line > 1  # the line of the entry in manifest.json
    assert not any("TOP-SECRET" in (f.text + f.message) for f in got)


def test_a_symlinked_member_pointing_outside_the_folder_is_refused(tmp_path):
    folder = corpus(tmp_path)
    outside = tmp_path / "outside.jsonl"
    outside.write_text(line_of(id="z", text="SECRET") + "\n")
    (folder / "train.jsonl").unlink()
    (folder / "train.jsonl").symlink_to(outside)
    got = findings(folder)
    assert ("manifest.json", "TG709") in {(Path(f.file).name, f.code) for f in got}
    assert not any("SECRET" in f.text for f in got)


def test_a_manifest_whose_instruction_count_differs_is_an_error(tmp_path):
    folder = corpus(tmp_path)
    edit_manifest(folder, lambda m: m["files"][0].update(instructions=5))
    got = [f for f in findings(folder) if f.code == "TG705"]
    assert len(got) == 1 and "5" in got[0].message and "2" in got[0].message and got[0].severity == "error"


def test_a_file_list_that_differs_from_the_folder_is_an_error(tmp_path):
    folder = corpus(tmp_path)
    write_jsonl(folder / "extra.jsonl", [ins(id="c", split="dev")])
    (folder / "repairs.jsonl").write_text('{"id": "a", "code": "TG102", "action": "repaired"}\n')  # a report: fine
    got = [(Path(f.file).name, f.code) for f in findings(folder)]
    assert got == [("extra.jsonl", "TG705")]
    edit_manifest(folder, lambda m: m["files"].append(dict(m["files"][0])))  # the same file listed twice
    assert ("manifest.json", "TG705") in [(Path(f.file).name, f.code) for f in findings(folder)]


def test_a_missing_member_file_is_a_finding_and_the_rest_is_validated(tmp_path):
    folder = corpus(tmp_path)
    edit_manifest(folder, lambda m: m["files"].insert(0, {"path": "gone.jsonl", "sha256": "0" * 64, "instructions": 1}))
    got = found(folder)
    assert ("manifest.json", 1, "TG705") not in got and [c for *_, c in got] == ["TG705"]


# --- strict JSON types, bounds and repeated keys -----------------------------------------------------------

@pytest.mark.parametrize("field, bad", [("start", '"2"'), ("start", "2.0"), ("start", "true"), ("start", "1e0"),
                                        ("end", str(2**64)), ("end", str(MAX_SPAN_INDEX + 1))])
def test_span_integers_are_strict_and_bounded(tmp_path, field, bad):
    good = line_of()  # the Theme argument's span, {"start":2,"end":2}: each bad value would have been coerced into it
    text = good.replace('{"start":2,', f'{{"start":{bad},', 1) if field == "start" else \
        good.replace('"start":2,"end":2}', f'"start":2,"end":{bad}}}', 1)
    assert text != good
    with pytest.raises(ValidationError, match=field):
        Instruction.model_validate_json(text)
    p = tmp_path / "c.jsonl"
    p.write_text(text + "\n", encoding="utf-8")
    got = findings(p)
    assert [f.code for f in got] == ["TG704"] and field in got[0].message


@pytest.mark.parametrize("old, new", [('"corpus":"c"}', '"corpus":"c","row":"3"}'),
                                      ('"corpus":"c"}', '"corpus":"c","row":true}'),
                                      ('"id":"x/1"', '"id":"x/1","updated_at":0')])
def test_other_typed_fields_are_strict(tmp_path, old, new):
    text = line_of(provenance={"corpus": "c"}).replace(old, new, 1)
    assert text != line_of(provenance={"corpus": "c"})
    with pytest.raises(ValidationError):
        Instruction.model_validate_json(text)


def test_span_indices_are_bounded_in_python_too():
    with pytest.raises(ValueError):
        Span(start=0, end=MAX_SPAN_INDEX + 1)
    assert Span(start=MAX_SPAN_INDEX, end=MAX_SPAN_INDEX).end == MAX_SPAN_INDEX


@pytest.mark.parametrize("text, key", [('{"a": 1, "a": 2}', "a"), ('{"a": {"b": 1, "c": 2, "b": 3}}', "b"),
                                       ('[{"x": 1}, {"y": 1, "y": 1}]', "y"), ('{"a": 1, "b": {"a": 2}}', None)])
def test_duplicate_key_finds_a_repeated_key_in_any_object(text, key):
    assert duplicate_key(text) == key


def test_a_repeated_key_in_a_canonical_record_is_a_finding(tmp_path):
    p = tmp_path / "c.jsonl"
    twice = line_of(split="train").replace('"split":"train"', '"split":"train","split":"test"')
    nested = line_of().replace('"start":0,"end":0', '"start":0,"end":0,"end":0', 1)
    p.write_text(line_of(id="ok") + "\n" + twice + "\n" + nested + "\n", encoding="utf-8")
    got = findings(p)
    assert [(f.line, f.code) for f in got] == [(2, "TG704"), (3, "TG704")]
    assert "'split'" in got[0].message and "'end'" in got[1].message


def test_load_json_refuses_repeated_keys_and_accepts_a_bom(tmp_path):
    p = tmp_path / "v.json"
    p.write_text('{"name": "a",\n "name": "b"}', encoding="utf-8")
    with pytest.raises(InputError) as e:
        load_json(p, what="vocabulary file")
    assert "'name'" in e.value.message and e.value.file == str(p)
    p.write_bytes(b"\xef\xbb\xbf" + b'{"name": "a"}')
    assert load_json(p) == {"name": "a"}


# --- text ---------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("char", ["\x00", "\x07", "\x7f", "\x9b"])
def test_control_characters_in_the_text_are_an_error(tmp_path, char):
    text = f"put the cup{char} on the table"
    p = tmp_path / "c.jsonl"
    write_jsonl(p, [ins(text=text, tokens=tuple(text.split()))])
    got = findings(p)
    assert [f.code for f in got] == ["TG604"] and f"U+{ord(char):04X}" in got[0].message
    csv_file = tmp_path / "train.csv"
    csv_file.write_text(HEADER + GOOD.replace("the cup,", f"the cup{char},", 1) + "\n", encoding="utf-8")
    assert "TG604" in {f.code for f in findings(csv_file)}


# --- vocabulary files ---------------------------------------------------------------------------------------

def vocab_file(tmp_path: Path, **change) -> Path:
    data = {"name": "kitchen", "version": "2", "classes": [{"name": "mug"}, {"name": "table"}]}
    data.update(change)
    p = tmp_path / "kitchen.json"
    p.write_text(json.dumps(data), encoding="utf-8")
    return p


@pytest.mark.parametrize("change, words", [
    (dict(classes=[{"name": "mug"}, {"name": "mug"}]), "twice"),
    (dict(classes=[{"name": "O"}]), "'O'"),
    (dict(classes=[{"name": "coffee mug"}]), "whitespace"),
    (dict(classes=[{"name": ""}]), "empty"),
    (dict(classes=[{"name": 3}]), "string"),
    (dict(classes=[{"name": "unk"}]), "unknown label"),
    (dict(classes=[]), "no classes"),
    (dict(classes="mug"), "list"),
    (dict(classes=["mug"]), "object"),
    (dict(version=1), "version"),
    (dict(name=""), "name"),
    (dict(name="kitchen@2"), "name"),
    (dict(unknown=""), "unknown"),
])
def test_a_bad_vocabulary_file_is_one_clear_error(tmp_path, change, words):
    p = vocab_file(tmp_path, **change)
    with pytest.raises(InputError) as e:
        load_vocabulary(str(p))
    assert words in e.value.message and e.value.file == str(p) and e.value.fix


def test_a_bad_vocabulary_file_is_exit_2_without_traceback(tmp_path, tage):
    corpus_file = tmp_path / "c.jsonl"
    write_jsonl(corpus_file, [ins()])
    p = vocab_file(tmp_path, classes=[{"name": 3}])
    r = tage("validate", corpus_file, "--vocabulary", p)
    assert r.code == 2 and "Traceback" not in r.err and "kitchen.json" in r.err
    latin = tmp_path / "latin.json"
    latin.write_bytes('{"name": "café", "version": "1", "classes": [{"name": "mug"}]}'.encode("latin-1"))
    r = tage("validate", corpus_file, "--vocabulary", latin)
    assert r.code == 2 and "vocabulary file is not UTF-8" in r.err and "latin.json" in r.err


def test_a_vocabulary_file_that_clashes_with_an_installed_one_is_refused(tmp_path):
    installed = schemas_dir() / "vocabularies" / "tage-release.json"
    fake = tmp_path / "tage-release.json"
    fake.write_text(json.dumps({"name": "tage-release", "version": "1", "classes": [{"name": "cup"}]}))
    with pytest.raises(InputError) as e:
        load_vocabulary(str(fake))
    assert "tage-release@1" in e.value.message and "installed" in e.value.message and e.value.file == str(fake)
    copy = tmp_path / "copy.json"
    copy.write_bytes(installed.read_bytes())  # the same content under another file name is the same vocabulary
    assert load_vocabulary(str(copy)).classes == load_vocabulary(DEFAULT_VOCABULARY).classes


def test_validate_refuses_a_clashing_vocabulary_file(tmp_path, tage):
    fake = tmp_path / "fake.json"
    fake.write_text(json.dumps({"name": "tage-release", "version": "1", "classes": [{"name": "cup"}]}))
    p = tmp_path / "c.jsonl"
    write_jsonl(p, [ins()])
    r = tage("validate", p, "--vocabulary", fake)
    assert r.code == 2 and "installed" in r.err


# --- one severity per code; BOMs ----------------------------------------------------------------------------

def test_a_finding_cannot_claim_another_severity_than_its_code():
    with pytest.raises(ValueError):
        Finding("f", 1, "TG703", "x", severity="warning")


def test_a_bom_is_the_same_warning_in_csv_and_jsonl(tmp_path):
    c = tmp_path / "train.csv"
    c.write_bytes(b"\xef\xbb\xbf" + (HEADER + GOOD + "\n").encode())
    j = tmp_path / "c.jsonl"
    j.write_bytes(b"\xef\xbb\xbf" + (line_of() + "\n").encode())
    got = findings(c, j)
    assert [(Path(f.file).name, f.line, f.code, f.severity) for f in got] == [
        ("train.csv", 1, "TG706", "warning"), ("c.jsonl", 1, "TG706", "warning")]
    assert all(f.severity == CODES[f.code][0] for f in got)


def test_severities_in_the_summary_agree_with_the_findings(tmp_path):
    folder = corpus(tmp_path)
    (folder / "train.jsonl").write_text((folder / "train.jsonl").read_text() + "\n")  # edited: sha256 differs
    c = tmp_path / "dev.csv"
    c.write_text(" input,tage_output,seq2seq_output\n" + GOOD + "\n", encoding="utf-8")
    got = findings(folder, c)
    assert {f.code for f in got} == {"TG707", "TG708"}
    assert all(f.severity == CODES[f.code][0] == "warning" for f in got)


# --- release CSV quoting ------------------------------------------------------------------------------------

def csv_rows(tmp_path: Path, *rows: str, name: str = "train.csv") -> Path:
    p = tmp_path / name
    p.write_text(HEADER + "".join(r + "\n" for r in rows), encoding="utf-8")
    return p


def test_an_unclosed_quote_in_the_middle_is_found_where_it_opens_and_later_rows_are_read(tmp_path):
    broken = 'put it down,0 0 Placing; 1 1 Theme,"placing : put , theme : it :unk'
    p = csv_rows(tmp_path, GOOD, broken, GOOD.replace("pick up the cup", "pick up the cup now", 1), REVERSED)
    got = found(p)
    assert ("train.csv", 3, "TG702") in got and ("train.csv", 5, "TG111") in got
    quote = next(f for f in findings(p) if f.code == "TG702")
    assert "quote" in quote.message
    rows = []
    with pytest.raises(InputError) as e:  # the importer's reading: the first error refuses the file
        rows.extend(read_release_csv(p))
    assert e.value.line == 3 and len(rows) == 1


def test_an_unclosed_quote_on_the_last_row_is_an_error(tmp_path):
    p = csv_rows(tmp_path, GOOD, 'pick up the mug,0 1 Picking; 3 3 Theme,"picking : pick up , theme : mug :cup')
    assert ("train.csv", 3, "TG702") in found(p)


def test_text_after_a_closing_quote_is_an_error(tmp_path):
    p = csv_rows(tmp_path, 'pick up the cup,0 1 Picking; 3 3 Theme,"picking : pick up"x , theme : cup :cup', REVERSED)
    assert {("train.csv", 2, "TG702"), ("train.csv", 3, "TG111")} <= set(found(p))


def test_a_field_over_the_csv_limit_is_reported_and_the_rest_is_validated(tmp_path):
    p = csv_rows(tmp_path, GOOD, "x" * 200_000 + ",0 0 Motion,motion : x", REVERSED)
    got = findings(p)
    big = [f for f in got if f.code == "TG702"]
    assert [f.line for f in big] == [3] and "longer" in big[0].message and "quot" not in (big[0].fix or "")
    assert ("train.csv", 4, "TG111") in found(p)


def test_a_header_with_a_repeated_column_is_a_header_problem(tmp_path):
    p = tmp_path / "train.csv"
    p.write_text("input,input,tage_output,seq2seq_output\n" + GOOD + "\n", encoding="utf-8")
    assert found(p) == [("train.csv", 1, "TG701")]


def test_rows_swallowed_by_an_open_quote_are_read_as_rows(tmp_path):
    # the open quote on line 3 closes at the stray quote of line 5 (followed by a comma, so csv accepts it)
    p = csv_rows(tmp_path, GOOD, 'put it,0 0 Placing,"placing : put', "go home,0 0 Motion; 1 0 Goal,motion : go",
                 'stop",0 0 Motion,motion : stop')
    got = found(p)
    assert ("train.csv", 3, "TG702") in got and ("train.csv", 4, "TG111") in got
    assert "line 5" in next(f for f in findings(p) if f.code == "TG702").message
    kept = tmp_path / "kept.csv"  # a quoted line break with no rows in it is a field like any other
    kept.write_text(HEADER + '"pick up\nthe cup",0 1 Picking; 3 3 Theme,"picking : pick up , theme : cup :cup"\n')
    assert [r.line for r in read_release_csv(kept)] == [2]


@settings(max_examples=150)
@given(st.lists(st.tuples(*[st.text(alphabet='ab ,"\'\\;|-:٣x', min_size=1, max_size=12)] * 3), min_size=1, max_size=6))
def test_what_the_writer_quotes_the_strict_reader_reads_back(tmp_path_factory, rows):
    p = tmp_path_factory.mktemp("csv") / "train.csv"
    write_release_csv(p, rows)
    problems: list = []
    back = [(r.input, r.tage_output, r.seq2seq_output) for r in read_release_csv(p, problems)]
    assert problems == [] and back == rows

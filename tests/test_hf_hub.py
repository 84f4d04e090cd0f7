"""`tage export hf-hub`: a folder for a dataset hub (Parquet per split, dataset card, Croissant), and its reader."""

from __future__ import annotations

import json
import sys

import pytest
from hypothesis import given

pytest.importorskip("pyarrow")

from conftest import HOUSEHOLD
from strategies import CORPORA, SETTINGS, by_split
from tage_data.corpus import (Manifest, dump_instruction, read_instructions, read_manifest, sha256_file,
                              write_corpus)
from tage_data.errors import InputError
from tage_data.exports.hf_datasets import row_of
from tage_data.exports.hf_hub import (CARD, CORPUS_FIELDS, CROISSANT, export_hf_hub, read_hf_hub, size_category,
                                      write_hf_hub)
from tage_data.model import Argument, Instruction, Provenance, Span, Status, Task


def header_of(folder) -> dict:
    """The card's YAML header, read by the hub's own client."""
    hub = pytest.importorskip("huggingface_hub")
    return hub.DatasetCard.load(folder / CARD).data.to_dict()


def go(i: int, split: str | None, type_: str = "Motion") -> Instruction:
    return Instruction(id=f"g/{i}", text="go to the door", tokens=("go", "to", "the", "door"), split=split,
                       tasks=(Task(span=Span(start=0, end=0), type=type_,
                                   arguments=(Argument(span=Span(start=3, end=3), type="Goal"),)),),
                       status=Status.done, provenance=Provenance(corpus="mine", row=i))


@pytest.fixture(scope="module")
def household_hub(tmp_path_factory):
    out = tmp_path_factory.mktemp("hub") / "out"
    export_hf_hub(HOUSEHOLD, out)
    return out


# --- the round trip, fuzzed -----------------------------------------------------------------------------------

@SETTINGS
@given(CORPORA.filter(bool))
def test_hub_folder_round_trips_every_field(tmp_path_factory, corpus):
    """Tasks, arguments, modifiers, every grounding layer, split, status, provenance, annotator, time stamps,
    notes: corpus -> hub folder -> canonical gives the same instructions, and the same canonical lines."""
    out = tmp_path_factory.mktemp("hub") / "out"
    report = write_hf_hub(corpus, out, manifest=Manifest(name="fuzz"))
    assert report.total == len(corpus) and not report.skipped
    back = list(read_hf_hub(out))
    assert by_split(back) == by_split(corpus)
    assert ({s: [dump_instruction(x) for x in xs] for s, xs in by_split(back).items()}
            == {s: [dump_instruction(x) for x in xs] for s, xs in by_split(corpus).items()})


def test_cli_round_trip_of_the_household_corpus_is_byte_identical(tage, tmp_path):
    r = tage("export", "hf-hub", HOUSEHOLD, "-o", tmp_path / "hub")
    assert r.code == 0, r.err
    assert "225 instructions" in r.err and "train.parquet (134)" in r.err
    r = tage("import", "hf-hub", tmp_path / "hub", "-o", tmp_path / "back")
    assert r.code == 0, r.err
    original, back = read_manifest(HOUSEHOLD), read_manifest(tmp_path / "back")
    assert [(f.path, f.sha256, f.split) for f in back.files] == [(f.path, f.sha256, f.split) for f in original.files]
    assert {k: getattr(back, k) for k in CORPUS_FIELDS} == {k: getattr(original, k) for k in CORPUS_FIELDS}
    r = tage("import", "hf-hub", tmp_path / "hub", "-o", tmp_path / "named", "--name", "again")
    assert r.code == 0 and read_manifest(tmp_path / "named").name == "again"


def test_the_same_corpus_gives_the_same_bytes(household_hub, tmp_path):
    export_hf_hub(HOUSEHOLD, tmp_path / "again")
    files = sorted(p.relative_to(household_hub) for p in household_hub.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(tmp_path / "again") for p in (tmp_path / "again").rglob("*") if p.is_file())
    assert all((household_hub / f).read_bytes() == (tmp_path / "again" / f).read_bytes() for f in files)


# --- what the hub and its tools read --------------------------------------------------------------------------

def test_load_dataset_gives_back_the_splits(household_hub, tmp_path):
    datasets = pytest.importorskip("datasets")
    dd = datasets.load_dataset(str(household_hub), cache_dir=str(tmp_path / "cache"))
    assert list(dd) == ["train", "dev", "test"]
    for split, rows in by_split(read_instructions(HOUSEHOLD)).items():
        assert dd[split].to_list() == [row_of(x) for x in rows]


def test_card_header_has_what_the_hub_reads(household_hub):
    card = (household_hub / CARD).read_text(encoding="utf-8")
    head = header_of(household_hub)
    assert head["license"] == "mit"  # the manifest's MIT, as the hub spells license ids
    assert head["pretty_name"] == "household"
    assert head["task_categories"] == ["token-classification"]
    assert head["size_categories"] == ["n<1K"]
    assert head["configs"] == [{"config_name": "default", "data_files": [
        {"split": s, "path": f"data/{s}.parquet"} for s in ("train", "dev", "test")]}]
    assert "citation" not in head  # the household manifest records none
    assert read_manifest(HOUSEHOLD).description in card
    # the datasheet: source, annotation, the validator's known issues (4 deliberate TG304 warnings)
    assert "- 225 instructions from `household`" in card
    assert "- status: done 225" in card and "`tage-release@1` (225 instructions)" in card
    assert "reports 0 errors and 4 warnings" in card
    assert "| TG304 | warning | the same task span and type in two substructures | 4 | `household/train/0056` |" in card


def test_card_takes_metadata_from_the_manifest_and_lists_errors_by_code(tmp_path):
    corpus = tmp_path / "c"
    cite = 'A. Author. 2024. "Going: a corpus": with colons.\nSecond line.'
    write_corpus(corpus, [go(1, "train"), go(2, "train", "Flying"), go(3, "train", "Flying"), go(4, "test")],
                 name="mine", license="CC-BY-4.0", citation=cite, homepage="https://example.org/mine",
                 description="My corpus.")
    export_hf_hub(corpus, tmp_path / "hub", pretty_name="My Corpus")
    card = (tmp_path / "hub" / CARD).read_text(encoding="utf-8")
    head = header_of(tmp_path / "hub")
    assert (head["license"], head["pretty_name"], head["citation"]) == ("cc-by-4.0", "My Corpus", cite)
    assert "My corpus." in card and "https://example.org/mine" in card and cite in card
    assert "| TG201 | error | unknown type | 2 | `g/2` |" in card
    assert "- 4 instructions from `mine`" in card


def test_a_corpus_without_a_license_says_so(tmp_path):
    (tmp_path / "c.jsonl").write_text(dump_instruction(go(1, None)) + "\n", encoding="utf-8")
    export_hf_hub(tmp_path / "c.jsonl", tmp_path / "hub")
    card = (tmp_path / "hub" / CARD).read_text(encoding="utf-8")
    head = header_of(tmp_path / "hub")
    assert head["license"] == "unknown" and head["pretty_name"] == "c"
    assert head["configs"][0]["data_files"] == [{"split": "instructions", "path": "data/instructions.parquet"}]
    assert "No license is recorded" in card and "reports no finding" in card
    assert list(read_hf_hub(tmp_path / "hub")) == [go(1, None)]


def test_size_categories():
    assert [size_category(n) for n in (1, 999, 1000, 99_999, 159_948, 10**9)] == [
        "n<1K", "n<1K", "1K<n<10K", "10K<n<100K", "100K<n<1M", "n>100M"]


def test_croissant_validates_and_its_records_are_the_instructions(household_hub):
    mlc = pytest.importorskip("mlcroissant")
    doc = json.loads((household_hub / CROISSANT).read_text(encoding="utf-8"))
    assert (doc["name"], doc["license"]) == ("household", "MIT")
    assert {f["contentUrl"]: f["sha256"] for f in doc["distribution"]} == {
        f"data/{s}.parquet": sha256_file(household_hub / "data" / f"{s}.parquet") for s in ("train", "dev", "test")}
    ds = mlc.Dataset(jsonld=household_hub / CROISSANT)
    assert not ds.metadata.ctx.issues.errors, ds.metadata.ctx.issues.report()
    # what a corpus manifest cannot say: a publication date, and (for this corpus) a citation
    assert all("datePublished" in w or "citeAs" in w for w in ds.metadata.ctx.issues.warnings)
    expected = [row_of(x) for x in read_instructions(HOUSEHOLD) if x.split == "dev"]
    records = list(ds.records("dev"))
    assert len(records) == len(expected)

    def text(v):
        return v.decode() if isinstance(v, bytes) else v

    for rec, row in zip(records, expected):
        got = {k.removeprefix("dev/"): v for k, v in rec.items()}
        for col in ("id", "text", "split", "status", "provenance", "annotator", "updated_at"):
            assert text(got[col]) == row[col]
        assert [text(t) for t in got["tokens"]] == row["tokens"] and list(got["notes"]) == row["notes"]
        assert [(g["dev/grounding/vocabulary"].decode(), [t.decode() for t in g["dev/grounding/tags"]])
                for g in got["grounding"]] == [(g["vocabulary"], g["tags"]) for g in row["grounding"]]
        # mlcroissant 1.1 reads one level of nesting; a task's arguments (two levels down) it does not.
        assert [(t["dev/tasks/start"], t["dev/tasks/end"], t["dev/tasks/type"].decode()) for t in got["tasks"]] == [
            (t["start"], t["end"], t["type"]) for t in row["tasks"]]


def test_croissant_describes_every_column_down_to_modifiers(household_hub):
    doc = json.loads((household_hub / CROISSANT).read_text(encoding="utf-8"))
    rs = {r["@id"]: r for r in doc["recordSet"]}
    assert list(rs) == ["train", "dev", "test"]
    fields = {f["name"]: f for f in rs["test"]["field"]}
    assert list(fields) == ["id", "text", "tokens", "tasks", "grounding", "split", "status", "provenance",
                            "annotator", "updated_at", "notes"]
    assert fields["tokens"]["repeated"] and fields["tokens"]["dataType"] == "sc:Text"
    args = {f["name"]: f for f in fields["tasks"]["subField"]}["arguments"]
    mods = {f["name"]: f for f in args["subField"]}["modifiers"]
    assert args["repeated"] and mods["repeated"]
    assert [(f["@id"], f["dataType"]) for f in mods["subField"]] == [
        ("test/tasks/arguments/modifiers/start", "sc:Integer"), ("test/tasks/arguments/modifiers/end", "sc:Integer"),
        ("test/tasks/arguments/modifiers/type", "sc:Text")]
    assert all(f["source"]["fileObject"]["@id"] == "data/test.parquet" for f in rs["test"]["field"])


# --- errors a user can cause ----------------------------------------------------------------------------------

def test_refuses_a_folder_it_did_not_write_and_keeps_an_earlier_export_on_failure(tage, tmp_path, household_hub):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    r = tage("export", "hf-hub", HOUSEHOLD, "-o", tmp_path / "mine")
    assert r.code == 2 and "refusing to replace" in r.err and "Traceback" not in r.err
    assert (tmp_path / "mine" / "notes.txt").read_text() == "keep me"

    out = tmp_path / "hub"
    export_hf_hub(HOUSEHOLD, out)
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    bad = tmp_path / "bad.jsonl"
    bad.write_text(dump_instruction(go(1, "train").model_copy(update={"split": "no good"})) + "\n", encoding="utf-8")
    r = tage("export", "hf-hub", bad, "-o", out)
    assert r.code == 2 and "'no good'" in r.err and "Traceback" not in r.err
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".hub")]  # no temp folder left behind


def test_an_empty_corpus_is_refused(tmp_path):
    (tmp_path / "empty.jsonl").write_text("", encoding="utf-8")
    with pytest.raises(InputError, match="no instructions"):
        export_hf_hub(tmp_path / "empty.jsonl", tmp_path / "hub")
    assert not (tmp_path / "hub").exists()


def test_import_names_a_changed_or_missing_file(tage, tmp_path):
    out = tmp_path / "hub"
    write_hf_hub([go(1, "train"), go(2, "dev")], out, manifest=Manifest(name="g"))
    (out / "data" / "dev.parquet").write_bytes(b"not parquet")
    r = tage("import", "hf-hub", out, "-o", tmp_path / "back")
    assert r.code == 2 and "dev.parquet" in r.err and "sha256" in r.err and "Traceback" not in r.err
    (out / "data" / "dev.parquet").unlink()
    r = tage("import", "hf-hub", out, "-o", tmp_path / "back")
    assert r.code == 2 and "data/dev.parquet is missing" in r.err
    r = tage("import", "hf-hub", tmp_path, "-o", tmp_path / "back")
    assert r.code == 2 and "export.json" in r.err
    info = json.loads((out / "export.json").read_text())
    for key, broken, says in [("corpus", {"name": "g", "version": 2}, "not a manifest's"),
                              ("data_files", {"dev": "data/dev.parquet"}, "'dev' has no file and sha256")]:
        (out / "export.json").write_text(json.dumps({**info, key: broken}))
        r = tage("import", "hf-hub", out, "-o", tmp_path / "back")
        assert r.code == 2 and says in r.err and "Traceback" not in r.err, r.err
    assert not (tmp_path / "back").exists()


def test_a_missing_hub_extra_is_named_before_anything_is_read(tage, tmp_path, monkeypatch, household_hub):
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # what an absent package looks like to import
    for args in (("export", "hf-hub", HOUSEHOLD), ("import", "hf-hub", household_hub)):
        r = tage(*args, "-o", tmp_path / "out")
        assert r.code == 2 and "`hub` extra" in r.err and "Traceback" not in r.err
        assert "pip install 'tage[hub]'" in r.err and not (tmp_path / "out").exists()


def test_the_hub_needs_pyarrow_only(tage, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "datasets", None)
    assert tage("export", "hf-hub", HOUSEHOLD, "-o", tmp_path / "hub").code == 0
    assert tage("import", "hf-hub", tmp_path / "hub", "-o", tmp_path / "out").code == 0
    assert len(read_instructions(tmp_path / "out")) == 225


def test_one_column_layout_for_datasets_and_parquet():
    datasets = pytest.importorskip("datasets")
    from tage_data.exports.hf_datasets import arrow_schema, features

    assert features(datasets).arrow_schema.remove_metadata() == arrow_schema()

"""Exports: the lossless ones round-trip exactly (import(export(x)) == x); the lossy ones round-trip what
they keep and list what they drop."""

import json
import sys
from datetime import datetime, timedelta, timezone
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from strategies import CORPORA, SETTINGS, by_split, instructions
from tage_data.corpus import read_instructions, write_corpus
from tage_data.errors import InputError, TageError
from tage_data.exports.conll import export_conll, read_conll
from tage_data.exports.common import ExportReport
from tage_data.exports.docbin import decode_docbin, encode_docbins, english_vocab, export_docbin, read_docbin
from tage_data.exports.seq2seq import export_seq2seq, read_seq2seq_export
from tage_data.model import Argument, GroundingLayer, Instruction, Modifier, Provenance, Span, Status, Task
from tage_data.exports.release import instruction_to_seq2seq

# Two instructions with every field in use, for the tests through real files (the property tests run in memory).
FULL = [
    Instruction(
        id="t/1", text="put  the red cup", tokens=("put", "the", "red", "cup"),
        tasks=(Task(span=Span(start=0, end=0), type="Placing", arguments=(
            Argument(span=Span(start=2, end=3), type="Theme", modifiers=(Modifier(span=Span(start=2, end=2),
                                                                                  type="isColour"),)),)),),
        grounding=(GroundingLayer(vocabulary="tage-release@1", tags=("O", "O", "B-cup", "I-cup")),
                   GroundingLayer(vocabulary="coco@1", tags=("O", "I-cup", "O", "B-cup"))),  # not well-formed BIO
        split="valid_seen", status=Status.in_progress,
        provenance=Provenance(corpus="x", original_id="o", file="f.csv", row=3, extra={"a": [1, {"b": None}], "c": 1.5}),
        annotator="ann", updated_at=datetime(2024, 1, 2, 3, 4, 5, tzinfo=timezone(timedelta(hours=5, minutes=30))),
        notes=("TG111: checked",)),
    Instruction(id="t/2", text="go", tokens=("go",)),
]


# --- spaCy DocBin: lossless -------------------------------------------------------------------------------

@pytest.mark.extra("nlp")
@SETTINGS
@given(CORPORA)
def test_docbin_round_trips_everything(corpus):
    """In memory: the bytes of each .spacy file, as export_docbin writes them and read_docbin reads them."""
    report = ExportReport()
    files = encode_docbins(corpus, report)
    assert report.total == len(corpus) and not report.skipped
    assert set(files) == {x.split or "instructions" for x in corpus}
    back = [ins for name, data in files.items() for ins in decode_docbin(data, name)]
    assert by_split(back) == by_split(corpus)


@pytest.mark.extra("nlp")
def test_docbin_files_carry_every_field(tmp_path):
    export_docbin(FULL, tmp_path / "out")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["export.json", "instructions.spacy",
                                                                     "valid_seen.spacy"]
    assert by_split(list(read_docbin(tmp_path / "out"))) == by_split(FULL)


@pytest.mark.extra("nlp")
def test_docbin_layout_is_what_spacy_users_expect(tmp_path):
    import spacy
    from spacy.tokens import DocBin

    ins = Instruction(
        id="t/1", text="put the red cup on the table", tokens=tuple("put the red cup on the table".split()),
        tasks=(Task(span=Span(start=0, end=0), type="Placing", arguments=(
            Argument(span=Span(start=2, end=3), type="Theme"), Argument(span=Span(start=6, end=6), type="Goal"))),),
        grounding=(GroundingLayer(vocabulary="tage-release@1", tags=("O", "O", "B-cup", "I-cup", "O", "O", "B-table")),
                   GroundingLayer(vocabulary="coco@1", tags=("O", "O", "O", "B-cup", "O", "O", "B-dining_table"))),
        split="train", status=Status.done)
    export_docbin([ins], tmp_path / "out")
    doc = next(DocBin().from_disk(tmp_path / "out" / "train.spacy").get_docs(spacy.blank("en").vocab))
    assert [(e.text, e.label_) for e in doc.ents] == [("red cup", "cup"), ("table", "table")]
    assert [(s.text, s.label_) for s in doc.spans["tasks"]] == [("put", "Placing")]
    assert [(s.text, s.label_) for s in doc.spans["arguments"]] == [("red cup", "Theme"), ("table", "Goal")]
    assert doc.spans["arguments"].attrs["task"] == [0, 0]
    assert [(s.text, s.label_) for s in doc.spans["grounding:coco@1"]] == [("cup", "cup"), ("table", "dining_table")]
    assert list(read_docbin(tmp_path / "out")) == [ins]


# --- Hugging Face datasets: lossless, optional ------------------------------------------------------------

@SETTINGS
@given(CORPORA.filter(bool))
def test_hf_datasets_round_trips_everything(corpus):
    """In memory: the DatasetDict that export_hf_datasets saves and load_hf_datasets reads."""
    pytest.importorskip("datasets")
    from tage_data.exports.hf_datasets import decode_dataset_dict, encode_dataset_dict

    report = ExportReport()
    dd = encode_dataset_dict(corpus, report)
    assert report.total == len(corpus) and set(dd) == {x.split or "instructions" for x in corpus}
    assert by_split(list(decode_dataset_dict(dd, "memory"))) == by_split(corpus)


def test_hf_datasets_files_carry_every_field(tmp_path):
    pytest.importorskip("datasets")
    from tage_data.exports.hf_datasets import export_hf_datasets, load_hf_datasets

    export_hf_datasets(FULL, tmp_path / "out")
    assert by_split(list(load_hf_datasets(tmp_path / "out"))) == by_split(FULL)


def test_hf_datasets_columns(tmp_path):
    datasets = pytest.importorskip("datasets")
    from tage_data.exports.hf_datasets import export_hf_datasets

    ins = Instruction(id="a", text="go", tokens=("go",), tasks=(Task(span=Span(start=0, end=0), type="Motion"),),
                      split="dev")
    export_hf_datasets([ins], tmp_path / "out")
    dd = datasets.load_from_disk(str(tmp_path / "out" / "dataset"))
    row = dd["dev"][0]
    assert row["tokens"] == ["go"] and row["tasks"] == [{"start": 0, "end": 0, "type": "Motion", "arguments": []}]


def test_hf_datasets_without_the_package_says_how_to_install(tage, tmp_path, monkeypatch):
    corpus = tmp_path / "c"
    write_corpus(corpus, [Instruction(id="a", text="go", tokens=("go",))], name="c")
    monkeypatch.setitem(sys.modules, "datasets", None)  # what an absent package looks like to import
    from tage_data.exports.hf_datasets import export_hf_datasets, load_hf_datasets

    with pytest.raises(TageError, match="the `hf` extra"):
        export_hf_datasets([], tmp_path / "out")
    with pytest.raises(TageError, match="the `hf` extra"):
        list(load_hf_datasets(tmp_path))
    for command in (["export", "hf-datasets", corpus], ["import", "hf-datasets", tmp_path]):
        r = tage(*command, "-o", tmp_path / "out")
        assert r.code == 2 and "pip install 'tage[hf]'" in r.err, r.err
        assert not (tmp_path / "out").exists()


def test_spacy_without_the_package_says_how_to_install(tage, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "spacy", None)
    english_vocab.cache_clear()  # built once per process: build it again without spaCy
    with pytest.raises(TageError, match="the `nlp` extra"):
        export_docbin([], tmp_path / "out")
    with pytest.raises(TageError, match="the `nlp` extra"):
        list(decode_docbin(b"", "x.spacy"))
    corpus = Path(__file__).resolve().parents[1] / "corpora" / "household" / "corpus"
    for command in (["export", "spacy", corpus], ["import", "spacy", tmp_path]):
        r = tage(*command, "-o", tmp_path / "out")
        assert r.code == 2 and "pip install 'tage[nlp]'" in r.err, r.err
        assert not (tmp_path / "out").exists()
    monkeypatch.undo()
    english_vocab.cache_clear()


# --- seq2seq: lossy, round-trips its own view ---------------------------------------------------------------

@SETTINGS
@given(st.lists(instructions(), max_size=6), st.sampled_from(["jsonl", "tsv"]))
def test_seq2seq_round_trips_what_it_keeps(tmp_path_factory, corpus, fmt):
    corpus = [x.model_copy(update={"id": f"{x.id}-{i}"}) for i, x in enumerate(corpus)]
    out = tmp_path_factory.mktemp("s2s") / "out"
    report = export_seq2seq(corpus, out, fmt=fmt)
    assert report.total == len(corpus)
    back = list(read_seq2seq_export(out)) if corpus else []
    want = by_split(corpus)
    got = {}
    for p in back:
        got.setdefault(next(x.split for x in corpus if x.id == p.id), []).append(p)
    assert {s: [(p.id, p.source, p.target) for p in ps] for s, ps in got.items()} == {
        s: [(x.id, " ".join(x.tokens), instruction_to_seq2seq(x)) for x in xs] for s, xs in want.items()}


def test_seq2seq_skips_and_names_what_it_cannot_write(tmp_path):
    good = Instruction(id="g", text="Put the cup", tokens=("Put", "the", "cup"), tasks=(
        Task(span=Span(start=0, end=0), type="Placing", arguments=(Argument(span=Span(start=2, end=2), type="Theme"),)),))
    comma = good.model_copy(update={"id": "c", "text": "Put the ,", "tokens": ("Put", "the", ",")})
    todo = Instruction(id="t", text="walk", tokens=("walk",))
    report = export_seq2seq([good, comma, todo], tmp_path / "out")
    assert report.total == 1
    assert [i for i, _ in report.skipped] == ["c", "t"]
    rows = [json.loads(l) for l in (tmp_path / "out" / "instructions.jsonl").read_text().splitlines()]
    assert rows == [{"id": "g", "source": "Put the cup", "target": "placing : put , theme : cup :unk"}]
    info = json.loads((tmp_path / "out" / "export.json").read_text())
    assert "modifiers" in info["drops"] and info["skipped"] == 2


def test_seq2seq_reader_names_a_bad_line(tmp_path):
    export_seq2seq([], tmp_path / "out")
    f = tmp_path / "x.jsonl"
    f.write_text('{"id": "a", "source": "go", "target": "motion : go"}\n{"id": "b", "source": "go", "target": "motion go"}\n')
    with pytest.raises(InputError) as e:
        list(read_seq2seq_export(f))
    assert e.value.line == 2 and "target" in e.value.message


# --- CoNLL: lossy, round-trips one layer -----------------------------------------------------------------

@SETTINGS
@given(CORPORA)
def test_conll_round_trips_tokens_and_the_chosen_layer(tmp_path_factory, corpus):
    out = tmp_path_factory.mktemp("conll") / "out"
    kept = [x for x in corpus if x.layer("coco@1") is not None
            and x.id == x.id.strip() and not any(c in x.id for c in "\t\r\n")]
    if corpus and not kept:  # everything skipped: refused, and nothing is written
        with pytest.raises(InputError, match="nothing could be exported"):
            export_conll(corpus, out, vocabulary="coco@1")
        assert not out.exists()
        return
    report = export_conll(corpus, out, vocabulary="coco@1")
    assert report.total == len(kept) and len(report.skipped) == len(corpus) - len(kept)
    back = list(read_conll(out)) if kept else []
    assert sorted((s.id, s.tokens, s.tags) for s in back) == sorted(
        (x.id, x.tokens, x.layer("coco@1").tags) for x in kept)


def test_conll_file_shape_and_bad_input(tmp_path):
    ins = Instruction(id="a", text="# cup", tokens=("#", "cup"),
                      grounding=(GroundingLayer(vocabulary="tage-release@1", tags=("O", "B-cup")),), split="train")
    export_conll([ins], tmp_path / "out")
    text = (tmp_path / "out" / "train.conll").read_text()
    assert text == "# vocabulary = tage-release@1\n\n# id = a\n# text = # cup\n#\tO\ncup\tB-cup\n\n"
    assert [(s.id, s.tokens, s.tags) for s in read_conll(tmp_path / "out")] == [("a", ("#", "cup"), ("O", "B-cup"))]
    bad = tmp_path / "bad.conll"
    bad.write_text("# id = a\ncup B-cup\n")
    with pytest.raises(InputError) as e:
        list(read_conll(bad))
    assert e.value.line == 2


# --- shared behaviour --------------------------------------------------------------------------------------

def test_exports_never_replace_a_folder_they_did_not_write(tmp_path):
    keep = tmp_path / "mine"
    keep.mkdir()
    (keep / "notes.txt").write_text("precious")
    with pytest.raises(InputError, match="refusing"):
        export_conll([], keep)
    assert (keep / "notes.txt").read_text() == "precious"
    export_conll([], tmp_path / "again")
    export_conll([], tmp_path / "again")  # an earlier export is replaced


@pytest.mark.extra("nlp")  # it goes through every exporter, the spaCy one too
def test_spans_outside_the_tokens_are_skipped_not_truncated(tmp_path):
    ok = Instruction(id="ok", text="pick up the cup", tokens=("pick", "up", "the", "cup"), tasks=(
        Task(span=Span(start=0, end=1), type="Picking", arguments=(Argument(span=Span(start=3, end=3), type="Theme"),)),))
    bad = ok.model_copy(update={"id": "bad", "tasks": (
        Task(span=Span(start=0, end=1), type="Picking", arguments=(Argument(span=Span(start=3, end=6), type="Theme"),)),)})
    short = ok.model_copy(update={"id": "short", "grounding": (GroundingLayer(vocabulary="coco@1", tags=("O",)),)})
    for export in (export_seq2seq, export_docbin):
        report = export([ok, bad, short] if export is export_docbin else [ok, bad], tmp_path / export.__name__)
        assert report.total == 1
        assert [i for i, _ in report.skipped] == (["bad", "short"] if export is export_docbin else ["bad"])
        assert "outside" in report.skipped[0][1]


@pytest.mark.extra("nlp")  # it goes through every exporter, the spaCy one too
def test_unsafe_split_names_are_refused(tmp_path):
    """The data model refuses such a split (names.py), but a model_copy is not validated: every writer checks."""
    from tage_data.exports.hf_datasets import export_hf_datasets
    from tage_data.exports.release import export_release

    ins = Instruction(id="a", text="go", tokens=("go",), tasks=(Task(span=Span(start=0, end=0), type="Motion"),),
                      grounding=(GroundingLayer(vocabulary="tage-release@1", tags=("O",)),))
    for split in ("../evil", "/tmp/evil", "a b"):
        bad = ins.model_copy(update={"split": split})
        for export in (export_docbin, export_conll, export_seq2seq, export_hf_datasets, export_release):
            with pytest.raises(InputError, match="cannot be a file name"):
                export([bad], tmp_path / "out")
            assert sorted(p.name for p in tmp_path.iterdir()) == []


@pytest.mark.extra("nlp")
def test_cli_exports_and_spacy_import_round_trip(tage, tmp_path):
    ins = [Instruction(id=f"x/{i}", text="pick up the cup", tokens=("pick", "up", "the", "cup"), split=s,
                       tasks=(Task(span=Span(start=0, end=1), type="Picking",
                                   arguments=(Argument(span=Span(start=3, end=3), type="Theme"),)),),
                       grounding=(GroundingLayer(vocabulary="tage-release@1", tags=("O", "O", "O", "B-cup")),),
                       status=Status.done) for i, s in enumerate(["train", "dev"])]
    corpus = tmp_path / "c"
    write_corpus(corpus, ins, name="c")
    for fmt in ("seq2seq", "conll", "spacy"):
        r = tage("export", fmt, corpus, "-o", tmp_path / fmt)
        assert r.code == 0, r.err
        assert "wrote 2 instructions" in r.err
    assert tage("export", "seq2seq", corpus, "-o", tmp_path / "tsv", "--format", "tsv").code == 0
    assert (tmp_path / "tsv" / "train.tsv").read_text().splitlines()[1] == \
        "x/0\tpick up the cup\tpicking : pick up , theme : cup :cup"
    r = tage("import", "spacy", tmp_path / "spacy", "-o", tmp_path / "back")
    assert r.code == 0, r.err
    assert read_instructions(tmp_path / "back") == ins
    r = tage("export", "seq2seq", corpus, "-o", tmp_path / "x", "--format", "csv")
    assert r.code == 2 and "'csv' is not one of" in r.err


def test_help_says_what_each_lossy_export_drops(tage):
    from tage_data.exports import conll, seq2seq

    for fmt, module in (("seq2seq", seq2seq), ("conll", conll)):
        r = tage("export", fmt, "--help")
        flat = " ".join(r.out.split())
        assert f"Drops: {module.DROPS}" in flat
    for fmt in ("spacy", "hf-datasets"):
        assert "Drops nothing" in " ".join(tage("export", fmt, "--help").out.split())


@pytest.mark.extra("nlp")
@pytest.mark.shared
def test_release_round_trips_through_docbin(imported_release, tmp_path):
    corpus = read_instructions(imported_release)
    export_docbin(corpus, tmp_path / "out")
    assert list(read_docbin(tmp_path / "out")) == corpus


def test_exporting_nothing_leaves_an_earlier_export_as_it_was(tmp_path, tage):
    from pathlib import Path

    corpus = Path(__file__).resolve().parents[1] / "corpora" / "household" / "corpus"
    out = tmp_path / "conll"
    assert tage("export", "conll", corpus, "-o", out).code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    r = tage("export", "conll", corpus, "-o", out, "--vocabulary", "no-such@1")
    assert r.code == 2 and "nothing could be exported" in r.err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    r = tage("export", "conll", corpus, "-o", tmp_path / "new", "--vocabulary", "no-such@1")
    assert r.code == 2 and not (tmp_path / "new").exists()

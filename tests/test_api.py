"""The public Python API: the names the README's Python section shows, each importable from ``tage_data``."""

from __future__ import annotations

import pytest

import tage_data
from conftest import HOUSEHOLD
from tage_data import InputError


def test_load_gives_every_split_and_one_split():
    corpus = tage_data.load(HOUSEHOLD)
    assert {k: len(v) for k, v in corpus.items()} == {"train": 134, "dev": 24, "test": 67}
    assert all(isinstance(i, tage_data.Instruction) for i in corpus["dev"])
    test = tage_data.load(HOUSEHOLD, split="test")
    assert [i.id for i in test] == [i.id for i in corpus["test"]]
    with pytest.raises(InputError, match="no instructions of split 'valid'") as e:
        tage_data.load(HOUSEHOLD, split="valid")
    assert "dev, test, train" in e.value.fix


def test_iter_load_streams_the_same_instructions():
    it = tage_data.iter_load(HOUSEHOLD / "test.jsonl")
    assert not isinstance(it, list)
    assert list(it) == tage_data.load(HOUSEHOLD, split="test")


def test_load_reads_a_release_csv(tmp_path):
    csv = tmp_path / "test.csv"
    csv.write_text("input,tage_output,seq2seq_output\n"
                   "go to the door,0 0 Motion; 3 3 Goal,\"motion : go , goal : door :door\"\n")
    (ins,) = tage_data.load(csv, split="test")
    assert ins.tokens == ("go", "to", "the", "door") and ins.tasks[0].type == "Motion"
    assert ins.grounding[0].tags[3] == "B-door"


def test_load_of_an_unfetched_recipe_says_how_to_fetch(tmp_path, monkeypatch):
    monkeypatch.setenv("TAGE_DATA", str(tmp_path))
    with pytest.raises(InputError, match="has not been fetched") as e:
        tage_data.load("tage-release")
    assert "tage corpus fetch tage-release" in e.value.fix
    with pytest.raises(InputError, match="no such file or folder"):
        tage_data.load(tmp_path / "nowhere")


def test_load_a_fetched_recipe(release_dir, tmp_path, monkeypatch):
    monkeypatch.setenv("TAGE_DATA", str(tmp_path))
    (tmp_path / "tage-release").symlink_to(release_dir)
    corpus = tage_data.load("tage-release")
    assert {k: len(v) for k, v in corpus.items()} == {"train": 1180, "dev": 182, "test": 580}


def test_validate_returns_findings(tmp_path):
    assert all(f.severity == "warning" for f in tage_data.validate(HOUSEHOLD))
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"id":"a","text":"go","tokens":["go"],"tasks":[{"span":{"start":0,"end":3},"type":"Motion"}]}\n')
    codes = [f.code for f in tage_data.validate(bad)]
    assert "TG112" in codes
    assert tage_data.validate(bad, ignore=["TG1"]) == [f for f in tage_data.validate(bad) if not f.code.startswith("TG1")]


def test_every_public_name_resolves_and_has_a_docstring():
    for name in tage_data.__all__:
        obj = getattr(tage_data, name)
        if callable(obj) and not isinstance(obj, type(tage_data.DEFAULT_VOCABULARY)):
            assert (obj.__doc__ or "").strip(), f"tage_data.{name} has no docstring"


"""Errata (tage_data/errata.py): reviewed corrections applied at import, refused when they do not fit, and
never a partial corpus. The release rows here are written for these tests."""

from __future__ import annotations

import json

import pytest

from tage_data.converters.release import import_release
from tage_data.corpus import read_instructions
from tage_data.errata import bundled_errata, load_errata
from tage_data.errors import InputError

TRAIN_CSV = (
    "input,tage_output,seq2seq_output\n"
    "put the cup on the one closest to the door,0 0 Placing; 2 2 Theme; 6 6 Goal,"
    "\"placing : put , theme : cup :cup , goal : closest :closet\"\n"
    "go to the door,0 0 Motion; 3 3 Goal,\"motion : go , goal : door :door\"\n"
)
ERRATUM = {"id": "tage-release/train/0001", "finding": "TG408", "why": "a string match: the Goal is the one meant",
           "arguments": [{"task": 1, "argument": 2, "from": [6, 6], "to": [5, 5]}],
           "tags": [{"vocabulary": "tage-release@1", "token": 6, "from": "B-closet", "to": "O"}]}


@pytest.fixture
def release(tmp_path):
    folder = tmp_path / "release" / "data"
    folder.mkdir(parents=True)
    (folder / "train.csv").write_text(TRAIN_CSV, encoding="utf-8")
    return folder.parent


def _errata(tmp_path, *entries, corpus="tage-release"):
    path = tmp_path / "errata.json"
    path.write_text(json.dumps({"corpus": corpus, "entries": list(entries)}), encoding="utf-8")
    return path


def _train(out):
    return {i.id: i for i in read_instructions(out)}


def test_an_erratum_moves_the_argument_and_changes_the_tags_and_is_logged(release, tmp_path):
    import_release(release, tmp_path / "plain")
    plain = _train(tmp_path / "plain")
    out = tmp_path / "fixed"
    report = import_release(release, out, errata=_errata(tmp_path, ERRATUM))
    fixed = _train(out)
    ins = fixed["tage-release/train/0001"]
    assert plain["tage-release/train/0001"].grounding[0].tags[6] == "B-closet"
    assert ins.tasks[0].arguments[1].span.start == 5 and ins.grounding[0].tags[6] == "O"
    assert ins.tasks[0].arguments[0] == plain["tage-release/train/0001"].tasks[0].arguments[0]
    assert fixed["tage-release/train/0002"] == plain["tage-release/train/0002"]
    assert report.corrected == 1
    log = [json.loads(x) for x in (out / "repairs.jsonl").read_text().splitlines()]
    assert {"id": "tage-release/train/0001", "code": "TG408", "action": "corrected", "line": 2} .items() <= \
        next(e for e in log if e["action"] == "corrected").items()


@pytest.mark.parametrize("change, says", [
    ({"arguments": [{"task": 1, "argument": 2, "from": [7, 7], "to": [5, 5]}]}, "should be [7, 7], is [6, 6]"),
    ({"arguments": [{"task": 3, "argument": 1, "from": [6, 6], "to": [5, 5]}]}, "task 3, argument 1"),
    ({"arguments": [{"task": 1, "argument": 2, "from": [6, 6], "to": [5, 40]}]}, "inside the 10 tokens"),
    ({"tags": [{"vocabulary": "tage-release@1", "token": 6, "from": "O", "to": "B-cup"}]}, "should be 'O'"),
    ({"tags": [{"vocabulary": "tage-release@1", "token": 6, "from": "B-closet", "to": "I-cup"}]}, "breaks"),
    ({"tags": [{"vocabulary": "alfred-objects@1", "token": 6, "from": "O", "to": "B-Cup"}]}, "grounding layer"),
    ({"id": "tage-release/train/0099"}, "name no instruction"),
])
def test_an_erratum_that_does_not_fit_stops_the_import_and_writes_nothing(release, tmp_path, change, says):
    out = tmp_path / "out"
    import_release(release, out)
    before = (out / "train.jsonl").read_bytes()
    entry = {**ERRATUM, **change}
    with pytest.raises(InputError) as e:
        import_release(release, out, errata=_errata(tmp_path, entry))
    assert says in e.value.message and e.value.file.endswith("errata.json")
    assert (out / "train.jsonl").read_bytes() == before  # the earlier corpus stands


@pytest.mark.parametrize("data, says", [
    ({"corpus": "tage-release", "entries": [{**ERRATUM, "finding": "TG999"}]}, "not a finding code"),
    ({"corpus": "tage-release", "entries": [ERRATUM, ERRATUM]}, "a second time"),
    ({"corpus": "tage-release", "entries": [{**ERRATUM, "arguments": [], "tags": []}]}, "changes nothing"),
    ({"corpus": "tage-release", "entries": [{**ERRATUM, "tags": [{"token": "6"}]}]}, "not an errata file"),
    ({"entries": []}, "not an errata file"),
])
def test_a_malformed_errata_file_is_refused_with_its_name(tmp_path, data, says):
    path = tmp_path / "errata.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(InputError) as e:
        load_errata(path)
    assert says in e.value.message and e.value.file == str(path)


def test_errata_of_another_corpus_are_refused(release, tmp_path):
    with pytest.raises(InputError, match="not 'tage-release'"):
        import_release(release, tmp_path / "out", errata=_errata(tmp_path, ERRATUM, corpus="other"))


def test_the_bundled_errata_load_and_the_cli_refuses_a_corpus_without_any(release, tmp_path, tage):
    errata = load_errata(bundled_errata("tage-release"))
    assert errata.entries and all(e.id.startswith("tage-release/train/") for e in errata.entries)
    code, _, err = tage("import", "tage-release", release, "-o", tmp_path / "o", "--name", "mine", "--errata")
    assert code == 2 and "no errata for 'mine'" in err and not (tmp_path / "o").exists()


def test_a_corpus_name_that_is_a_path_never_reaches_outside_the_errata_folder(release, tmp_path, tage):
    code, _, err = tage("import", "tage-release", release, "-o", tmp_path / "o", "--name", "../tage-release",
                        "--errata")
    assert code == 2 and "cannot be a file name" in err and not (tmp_path / "o").exists()

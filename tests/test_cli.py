"""The CLI's promises: clear errors with exit code 2 and no traceback; the foundation commands work."""

import json

from tage_data.corpus import write_corpus
from tage_data.model import Instruction


def test_help_lists_the_commands(tage):
    r = tage("--help")
    assert r.code == 0
    for cmd in ("validate", "import", "export", "stats", "corpus", "schema", "inventory"):
        assert cmd in r.out


def test_import_of_a_missing_folder(tage, tmp_path):
    r = tage("import", "tage-release", tmp_path / "nope", "-o", tmp_path / "out")
    assert r.code == 2 and "no such file or folder" in r.err and "Traceback" not in r.err + r.out
    assert not (tmp_path / "out").exists()


def test_import_of_a_bad_csv_writes_nothing(tage, tmp_path):
    (tmp_path / "rel" / "data").mkdir(parents=True)
    (tmp_path / "rel" / "data" / "train.csv").write_text("input,tage_output,seq2seq_output\ngo,0 0 Motion,motion : go\n")
    (tmp_path / "rel" / "data" / "dev.csv").write_text("wrong,header\n")
    r = tage("import", "tage-release", tmp_path / "rel", "-o", tmp_path / "out")
    assert r.code == 2 and "dev.csv:1" in r.err and "header" in r.err
    assert not (tmp_path / "out").exists()


def test_import_small_release_and_stats(tage, tmp_path):
    (tmp_path / "rel").mkdir()
    (tmp_path / "rel" / "train.csv").write_text(
        "input,tage_output,seq2seq_output\n"
        "go to the door,0 0 Motion;  3 3 Goal,\"motion : go , goal : door :door\"\n"
        "take the cup and put it on the table,0 0 Picking; 2 2 Theme | 4 4 Placing; 2 2 Theme; 8 8 Goal,"
        "\"picking : take , theme : cup :cup ; placing : put , theme : cup :cup , goal : table :table\"\n")
    r = tage("import", "tage-release", tmp_path / "rel", "-o", tmp_path / "out")
    assert r.code == 0, r.err
    assert "1 repairs in 1 rows" in r.err
    r = tage("stats", tmp_path / "out", "--json")
    s = json.loads(r.out)["splits"]["train"]
    assert (s["instructions"], s["single_task"], s["multi_task"], s["tasks"]) == (2, 1, 1, 3)
    assert s["grounding_labels"] == {"tage-release@1:cup": 1, "tage-release@1:door": 1, "tage-release@1:table": 1}
    assert tage("validate", tmp_path / "out").code == 0


def test_stats_tables(tage, tmp_path):
    write_corpus(tmp_path / "c", [Instruction(id="a", text="go", tokens=("go",), split="dev")], name="x")
    r = tage("stats", tmp_path / "c")
    assert r.code == 0 and "instructions" in r.out and "dev" in r.out


def test_schemas_are_fresh(tage):
    r = tage("schema", "--check")
    assert r.code == 0, "run `tage schema` to refresh schemas/jsonschema"


def test_inventory_lists_types(tage):
    r = tage("inventory", "--kind", "argument")
    assert r.code == 0 and "Container_portal" in r.out
    assert tage("inventory", "--kind", "colour").code == 2


def test_corpus_fetch_verifies_before_writing(tage, tmp_path, monkeypatch):
    import hashlib

    src = tmp_path / "src"
    src.mkdir()
    (src / "a.txt").write_text("hello")
    recipes = tmp_path / "recipes"
    recipes.mkdir()
    good = hashlib.sha256(b"hello").hexdigest()
    (recipes / "toy.json").write_text(json.dumps({"name": "toy", "files": [{"path": "a.txt", "sha256": good}]}))
    monkeypatch.setenv("TAGE_RECIPES", str(recipes))
    assert tage("corpus", "fetch", "toy", "--from", src, "-o", tmp_path / "dst").code == 0
    assert (tmp_path / "dst" / "a.txt").read_text() == "hello"
    assert tage("corpus", "verify", "toy", tmp_path / "dst").code == 0
    (src / "a.txt").write_text("tampered")
    r = tage("corpus", "fetch", "toy", "--from", src, "-o", tmp_path / "dst2")
    assert r.code == 2 and "sha256" in r.err and not (tmp_path / "dst2").exists()
    (tmp_path / "dst" / "a.txt").write_text("x")
    assert tage("corpus", "verify", "toy", tmp_path / "dst").code == 1
    assert tage("corpus", "fetch", "nope").code == 2

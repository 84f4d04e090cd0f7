import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from strategies import instructions
from tage_data.corpus import iter_records, read_instructions, read_manifest, write_corpus, write_jsonl
from tage_data.errors import InputError
from tage_data.model import Instruction


@settings(max_examples=60, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(instructions(), min_size=1, max_size=8, unique_by=lambda i: i.id))
def test_corpus_round_trip(tmp_path_factory, items):
    folder = tmp_path_factory.mktemp("c") / "corpus"
    write_corpus(folder, items, name="t")
    back = read_instructions(folder)
    # files are per split, so compare as sets keyed by id, and per-file order is kept
    assert sorted(back, key=lambda i: i.id) == sorted(items, key=lambda i: i.id)
    for split in {i.split for i in items}:
        assert [i for i in back if i.split == split] == [i for i in items if i.split == split]


@given(instructions())
def test_json_line_round_trip(ins):
    from tage_data.corpus import dump_instruction

    assert Instruction.model_validate_json(dump_instruction(ins)) == ins


def test_manifest_lists_files_with_sha256(tmp_path):
    from tage_data.corpus import sha256_file
    from strategies import INV  # noqa: F401  (inventory loads)

    ins = Instruction(id="a", text="go", tokens=("go",), split="train")
    write_corpus(tmp_path / "c", [ins], name="t", license="MIT")
    m = read_manifest(tmp_path / "c")
    assert m.license == "MIT" and [f.path for f in m.files] == ["train.jsonl"]
    assert m.files[0].sha256 == sha256_file(tmp_path / "c" / "train.jsonl")
    assert m.files[0].instructions == 1 and "task_types.json" in m.inventories


def test_failed_write_leaves_the_old_corpus(tmp_path):
    good = [Instruction(id="a", text="go", tokens=("go",))]
    write_corpus(tmp_path / "c", good, name="t")
    before = {p.name: p.read_bytes() for p in (tmp_path / "c").iterdir()}

    def broken():
        yield Instruction(id="b", text="stop", tokens=("stop",))
        raise RuntimeError("crash mid-write")

    with pytest.raises(RuntimeError):
        write_corpus(tmp_path / "c", broken(), name="t")
    assert {p.name: p.read_bytes() for p in (tmp_path / "c").iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["c"]  # no temp folder left behind


def test_refuses_to_replace_a_folder_that_is_not_a_corpus(tmp_path):
    (tmp_path / "x").mkdir()
    (tmp_path / "x" / "precious.txt").write_text("keep me")
    with pytest.raises(InputError, match="not a tagE corpus"):
        write_corpus(tmp_path / "x", [], name="t")
    assert (tmp_path / "x" / "precious.txt").read_text() == "keep me"


def test_bad_line_is_reported_with_file_and_line(tmp_path):
    p = tmp_path / "c.jsonl"
    ok = Instruction(id="a", text="go", tokens=("go",))
    write_jsonl(p, [ok])
    p.write_text(p.read_text() + json.dumps({"id": "b", "text": "x", "tokens": ["x"], "tasks": [
        {"span": {"start": 2, "end": 1}, "type": "Motion"}]}) + "\n")
    with pytest.raises(InputError) as e:
        list(iter_records(p))
    assert e.value.file == str(p) and e.value.line == 2
    assert "before its start" in e.value.message


def test_streaming_keeps_line_numbers(tmp_path):
    p = tmp_path / "c.jsonl"
    write_jsonl(p, [Instruction(id=str(i), text="go", tokens=("go",)) for i in range(3)])
    p.write_text(p.read_text().replace("\n", "\n\n", 1))  # a blank line shifts the rest
    assert [r.line for r in iter_records(p)] == [1, 3, 4]


def test_a_swap_killed_between_its_renames_is_recovered(tmp_path):
    import os

    write_corpus(tmp_path / "c", [Instruction(id="a", text="go", tokens=("go",))], name="t")
    os.replace(tmp_path / "c", tmp_path / ".c.old")  # as if killed right after moving the old version aside
    assert [i.id for i in read_instructions(tmp_path / "c")] == ["a"]
    assert (tmp_path / "c" / "manifest.json").exists() and not (tmp_path / ".c.old").exists()

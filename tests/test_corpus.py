import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from strategies import instructions
from tage_data.corpus import (corpus_layout, dump_instruction, iter_records, parse_line, read_instructions, read_manifest,
                               write_corpus, write_jsonl)
from tage_data.errors import InputError
from tage_data.model import Instruction


@settings(max_examples=60)
@given(st.lists(instructions(), min_size=1, max_size=8, unique_by=lambda i: i.id))
def test_corpus_round_trip(items):
    """In memory: the layout write_corpus writes (one file per split, order kept in each) and its JSON lines."""
    files: dict[str, list[str]] = {}
    for placed in corpus_layout(items):
        assert placed.file == f"{placed.split or 'instructions'}.jsonl" and placed.split == placed.instruction.split
        files.setdefault(placed.file, []).append(dump_instruction(placed.instruction))
    back = [parse_line(line, file, n) for file, lines in files.items() for n, line in enumerate(lines, 1)]
    assert sorted(back, key=lambda i: i.id) == sorted(items, key=lambda i: i.id)
    for split in {i.split for i in items}:
        assert [i for i in back if i.split == split] == [i for i in items if i.split == split]


def test_corpus_folder_round_trip(tmp_path):
    """Through the real files: what the layout says is what the folder holds and what reads back."""
    items = [Instruction(id=f"{s}/{i}", text="go", tokens=("go",), split=s) for i, s in enumerate(["dev", None, "dev", "a.b"])]
    m = write_corpus(tmp_path / "c", items, name="t")
    assert [(f.path, f.split, f.instructions) for f in m.files] == [("dev.jsonl", "dev", 2), ("instructions.jsonl", None, 1),
                                                                     ("a.b.jsonl", "a.b", 1)]
    assert read_instructions(tmp_path / "c") == [items[0], items[2], items[1], items[3]]
    m = write_corpus(tmp_path / "one", items, name="t", split_files=False)
    assert [f.path for f in m.files] == ["instructions.jsonl"] and read_instructions(tmp_path / "one") == items


def test_extra_files_go_into_the_same_swap(tmp_path):
    ins = [Instruction(id="a", text="go", tokens=("go",), split="train")]
    report = {"written": 0}

    def counted():
        for i in ins:
            report["written"] += 1
            yield i

    # a report file is asked for once every instruction is written, so it can count them
    write_corpus(tmp_path / "c", counted(), name="t", extra_files=lambda: {"report.json": json.dumps(report)})
    assert json.loads((tmp_path / "c" / "report.json").read_text()) == {"written": 1}
    copied = tmp_path / "notes.txt"
    copied.write_bytes(b"kept\n")
    write_corpus(tmp_path / "d", ins, name="t", extra_files=[copied])
    assert (tmp_path / "d" / "notes.txt").read_bytes() == b"kept\n"
    before = {p.name: p.read_bytes() for p in (tmp_path / "c").iterdir()}
    for bad in ("train.jsonl", "manifest.json", "../x.txt"):
        with pytest.raises(InputError, match="cannot go beside the instruction files"):
            write_corpus(tmp_path / "c", ins, name="t", extra_files=lambda: {bad: "x"})
        assert {p.name: p.read_bytes() for p in (tmp_path / "c").iterdir()} == before
    assert not (tmp_path / "x.txt").exists()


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
    with pytest.raises(InputError, match="not an earlier tagE corpus folder"):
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


def test_import_corpus_writes_instructions_report_and_metadata_in_one_swap(tmp_path):
    from tage_data.converters.base import Converter, CorpusInfo, import_corpus

    class Toy(Converter):
        def __init__(self, fail: bool = False):
            self.info = CorpusInfo.from_recipe("huric", name="toy", version="7")
            self.report, self.fail = {"read": 0}, fail

        def inputs(self):
            return ()

        def instructions(self):
            for i in range(3):
                self.report["read"] += 1
                yield Instruction(id=f"toy/{i}", text="go", tokens=("go",), split="train")

        def report_files(self):
            if self.fail:
                raise OSError("disk full")
            return {"toy-report.json": json.dumps(self.report)}

    assert import_corpus(Toy(), tmp_path / "c") == {"read": 3}
    m = read_manifest(tmp_path / "c")
    assert (m.name, m.version, m.license) == ("toy", "7", "Apache-2.0")  # the recipe's, but for what was overridden
    assert json.loads((tmp_path / "c" / "toy-report.json").read_text()) == {"read": 3}
    before = {p.name: p.read_bytes() for p in (tmp_path / "c").iterdir()}
    with pytest.raises(InputError, match="disk full"):
        import_corpus(Toy(fail=True), tmp_path / "c")
    assert {p.name: p.read_bytes() for p in (tmp_path / "c").iterdir()} == before


def test_a_split_name_that_is_not_a_file_name_is_refused(tmp_path):
    """The data model refuses such a split (names.py), but a model_copy is not validated: the writer checks too."""
    go = Instruction(id="a", text="go", tokens=("go",))
    for split in ("../evil", "a/b", ".hidden", "/abs/x", "valid seen"):
        with pytest.raises(InputError, match="cannot be a file name"):
            write_corpus(tmp_path / "c", [go.model_copy(update={"split": split})], name="t")
        assert sorted(p.name for p in tmp_path.iterdir()) == []  # nothing beside the corpus either
    write_corpus(tmp_path / "c", [go.model_copy(update={"split": "valid_seen.2"})], name="t")
    assert [p.name for p in (tmp_path / "c").iterdir() if p.suffix == ".jsonl"] == ["valid_seen.2.jsonl"]


def test_a_file_layout_cannot_leave_the_folder(tmp_path):
    go = Instruction(id="a", text="go", tokens=("go",))
    for name in ("../x.jsonl", "/tmp/x.jsonl", "a/../../x.jsonl", ".x.jsonl"):
        with pytest.raises(InputError, match="cannot be a file of the corpus folder"):
            write_corpus(tmp_path / "c", [go], name="t", file_of=lambda i, ins, name=name: (name, None))
    assert sorted(p.name for p in tmp_path.iterdir()) == []
    m = write_corpus(tmp_path / "c", [go], name="t", file_of=lambda i, ins: ("train/0000000-x.jsonl", "train"))
    assert [f.path for f in m.files] == ["train/0000000-x.jsonl"] and read_instructions(tmp_path / "c") == [go]


@pytest.mark.parametrize("entry", ["../../secret.jsonl", "ABSOLUTE", "sub/../../secret.jsonl", "link.jsonl"])
def test_readers_never_open_a_manifest_entry_outside_the_folder(tmp_path, entry):
    """Measured: a manifest listing ../../etc/passwd made stats and export read that file."""
    secret = tmp_path / "secret.jsonl"
    write_jsonl(secret, [Instruction(id="secret", text="TOP SECRET", tokens=("TOP", "SECRET"))])
    folder = tmp_path / "deep" / "er"
    folder.parent.mkdir()
    write_corpus(folder, [Instruction(id="a", text="go", tokens=("go",))], name="t")
    if entry == "link.jsonl":
        (folder / entry).symlink_to(secret)
    m = json.loads((folder / "manifest.json").read_text())
    m["files"].append({"path": str(secret) if entry == "ABSOLUTE" else entry, "sha256": "0" * 64, "instructions": 1})
    (folder / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(InputError) as e:
        list(iter_records(folder))
    assert "not a file of this folder" in e.value.message and e.value.file.endswith("manifest.json")
    assert "TOP SECRET" not in str(e.value)


def test_a_manifest_or_member_that_cannot_be_read_is_one_message(tmp_path):
    folder = tmp_path / "c"
    write_corpus(folder, [Instruction(id="a", text="go", tokens=("go",), split="train")], name="t")
    (folder / "manifest.json").write_text('{"name": ')
    with pytest.raises(InputError, match="invalid manifest") as e:
        list(iter_records(folder))
    assert e.value.file.endswith("manifest.json")
    (folder / "manifest.json").unlink()
    (folder / "manifest.json").symlink_to("manifest.json")
    with pytest.raises(InputError, match="symbolic link loop"):
        list(iter_records(folder))

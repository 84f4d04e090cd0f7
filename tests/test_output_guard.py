"""The output guard (issue 12, part B): every command that writes refuses an output that is or holds its input, a
folder that is not an earlier output of its kind, and an empty output over a full one; it builds everything in one
temp folder and swaps once; a user's mistake is one message and exit 2, never a traceback, and the old output stays
byte for byte as it was.

The fault table drives every writing command through each fault. Each case first writes a good output, then breaks
something and runs the command again: no traceback, exit 2, the folder holding the output hashed the same before
and after (so nothing was left beside it either).
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import json
import logging
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from tage_data.atomic import atomic_directory
from tage_data.corpus import MANIFEST, dump_instruction, iter_lines, read_instructions, read_manifest, write_corpus
from tage_data.errors import InputError, TageError
from tage_data.inventory import DEFAULT_VOCABULARY
from tage_data.model import Argument, GroundingLayer, Instruction, Span, Status, Task

pytestmark = pytest.mark.extra("nlp", "hf", "hub")

REPO = Path(__file__).resolve().parents[1]
FIXTURES = REPO / "tests" / "fixtures"
HEADER = "input,tage_output,seq2seq_output\n"
ROWS = ('go to the door,0 0 Motion; 3 3 Goal,"motion : go , goal : door :door"\n'
        'pick up the cup,0 1 Picking; 3 3 Theme,"picking : pick up , theme : cup :cup"\n')


# --- helpers ------------------------------------------------------------------------------------------------

def make(i: int, split: str | None = "train") -> Instruction:
    words = ["put", "the", f"cup{i}", "on", "the", "table"]
    return Instruction(
        id=f"g/{i}", text=" ".join(words), tokens=tuple(words), split=split, status=Status.done,
        tasks=(Task(span=Span(start=0, end=0), type="Placing", arguments=(
            Argument(span=Span(start=2, end=2), type="Theme"), Argument(span=Span(start=5, end=5), type="Goal"))),),
        grounding=(GroundingLayer(vocabulary=DEFAULT_VOCABULARY, tags=("O", "O", "B-cup", "O", "O", "B-table")),))


def small_corpus(folder: Path, n: int = 10) -> Path:
    splits = ["train"] * 6 + ["dev"] * 2 + ["test"] * 2
    write_corpus(folder, [make(i, splits[i % 10]) for i in range(n)], name="small")
    return folder


def tree(path: Path) -> dict[str, str]:
    """Every entry under ``path`` (itself included): a file's sha256, a link's target, a folder's mode."""
    out: dict[str, str] = {}

    def entry(p: Path, rel: str) -> None:
        st = p.lstat()
        if p.is_symlink():
            out[rel] = "-> " + os.readlink(p)
        elif p.is_dir():
            out[rel] = f"dir {st.st_mode & 0o7777:o}"
            for child in sorted(p.iterdir()):
                entry(child, f"{rel}/{child.name}")
        elif p.is_file():
            out[rel] = f"{st.st_mode & 0o7777:o} " + hashlib.sha256(p.read_bytes()).hexdigest()
        else:
            out[rel] = "special"

    if os.path.lexists(path):
        entry(path, ".")
    return out


# Root ignores file modes (CAP_DAC_OVERRIDE), so a read-only folder is read-only only without those capabilities.
# They are per thread and stay permitted: dropped from the effective set for a block, then raised again.
_DAC = (1 << 1) | (1 << 2)  # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH


class _CapHeader(ctypes.Structure):
    _fields_ = [("version", ctypes.c_uint32), ("pid", ctypes.c_int)]


class _CapData(ctypes.Structure):
    _fields_ = [("effective", ctypes.c_uint32), ("permitted", ctypes.c_uint32), ("inheritable", ctypes.c_uint32)]


@contextlib.contextmanager
def unprivileged():
    """File modes apply in this block, also when the tests run as root; skips where that cannot be arranged."""
    if os.geteuid() != 0:
        yield
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        header, data = _CapHeader(0x20080522, 0), (_CapData * 2)()
        if libc.capget(ctypes.byref(header), data) != 0:
            raise OSError(ctypes.get_errno(), "capget")
        saved = data[0].effective
        data[0].effective &= ~_DAC
        if libc.capset(ctypes.byref(header), data) != 0:
            raise OSError(ctypes.get_errno(), "capset")
    except (OSError, AttributeError) as e:
        pytest.skip(f"running as root and cannot drop CAP_DAC_OVERRIDE ({e})")
    try:
        yield
    finally:
        data[0].effective = saved
        libc.capset(ctypes.byref(header), data)


@contextlib.contextmanager
def memory_capped(extra: int = 1 << 30):
    """A regression that reads /dev/zero whole must fail this test with a MemoryError, not exhaust the machine."""
    import resource

    used = int(re.search(r"VmData:\s+(\d+) kB", Path("/proc/self/status").read_text()).group(1)) * 1024
    soft, hard = resource.getrlimit(resource.RLIMIT_DATA)
    resource.setrlimit(resource.RLIMIT_DATA, (used + extra, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_DATA, (soft, hard))


def assert_refused(r, *words: str) -> None:
    assert "Traceback" not in r.err + r.out, r.err
    assert r.code == 2, (r.code, r.err)
    for w in words:
        assert w in r.err, (w, r.err)


# --- the writing commands -----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def sources(tmp_path_factory) -> Path:
    """One good input of every kind, built once; each test copies what it needs."""
    from tage_data.exports.docbin import export_docbin
    from tage_data.exports.hf_datasets import export_hf_datasets
    from tage_data.exports.hf_hub import export_hf_hub

    root = tmp_path_factory.mktemp("sources")
    corpus = small_corpus(root / "corpus")
    (root / "release").mkdir()
    (root / "release" / "train.csv").write_text(HEADER + ROWS, encoding="utf-8")
    shutil.copytree(FIXTURES / "huric", root / "huric")
    (root / "alfred").mkdir()
    shutil.copy(FIXTURES / "alfred" / "annotations.jsonl", root / "alfred" / "annotations.jsonl")
    items = read_instructions(corpus)
    export_docbin(items, root / "spacy")
    export_hf_datasets(items, root / "hf-datasets")
    export_hf_hub(corpus, root / "hf-hub")
    write_corpus(root / "empty-corpus", [], name="empty")
    (root / "empty-release").mkdir()
    (root / "empty-release" / "train.csv").write_text(HEADER, encoding="utf-8")
    export_docbin([], root / "empty-spacy")
    export_hf_datasets([], root / "empty-hf-datasets")
    return root


@dataclass(frozen=True)
class Command:
    name: str
    source: str  # the kind of input it reads (a folder in ``sources``)
    argv: Callable[[Path, Path], list]  # (input, output) -> arguments
    output: str  # "corpus", "export" or "assignment": what it writes

    def input_path(self, folder: Path) -> Path:
        return folder / "annotations.jsonl" if self.source == "alfred" else folder

    def __str__(self) -> str:
        return self.name


def _export(fmt: str) -> Command:
    return Command(f"export {fmt}", "corpus", lambda i, o: ["export", fmt, i, "-o", o], "export")


def _import(fmt: str, source: str | None = None) -> Command:
    return Command(f"import {fmt}", source or fmt, lambda i, o: ["import", fmt, i, "-o", o], "corpus")


COMMANDS = [
    _import("tage-release", "release"), _import("huric"), _import("alfred"), _import("spacy"),
    _import("hf-datasets"), _import("hf-hub"),
    *(_export(f) for f in ("tage-release", "conll", "seq2seq", "spacy", "hf-datasets", "hf-hub")),
    Command("split", "corpus", lambda i, o: ["split", i, "-o", o], "corpus"),
    Command("ground", "corpus", lambda i, o: ["ground", i, "--vocabulary", "alfred-objects", "-o", o], "corpus"),
    Command("assign", "corpus", lambda i, o: ["assign", i, "--annotators", "ana,ben", "-o", o], "assignment"),
    Command("merge", "corpus", lambda i, o: ["merge", i, i.with_name(i.name + "-b"), "-o", o], "corpus"),
]
CORPUS_READERS = [c for c in COMMANDS if c.source == "corpus"]

@dataclass
class Case:
    """A command that has written a good output once: ``inp`` is its input, ``out`` its output."""

    command: Command
    inp: Path
    out: Path
    root: Path
    run: Callable

    def again(self, *extra):
        return self.run(*self.command.argv(self.command.input_path(self.inp), self.out), *extra)


_EARLIER: dict[tuple[Path, str], Path] = {}  # (sources, command name) -> its good output, written once


def prepared(command: Command, sources: Path, tmp_path: Path, tage) -> Case:
    """A copy of the command's input and of the good output it wrote from it (written once, then copied)."""
    inp = tmp_path / "in" / command.source
    shutil.copytree(sources / command.source, inp)
    if command.name == "merge":
        shutil.copytree(inp, inp.with_name(inp.name + "-b"))
    case = Case(command, inp, tmp_path / "out" / "OUT", tmp_path, tage)
    case.out.parent.mkdir()
    key = (sources, command.name)
    if key not in _EARLIER:
        r = case.again()
        assert r.code == 0, r.err
        _EARLIER[key] = sources / "earlier" / command.name.replace(" ", "-")
        shutil.copytree(case.out, _EARLIER[key], symlinks=True)
    else:
        shutil.copytree(_EARLIER[key], case.out, symlinks=True)
    return case


def expect_refusal(case: Case, *words: str, watched: Path | None = None) -> None:
    """Run the command again: exit 2, no traceback, nothing changed in the folder holding the output."""
    watched = watched or case.out.parent
    before = tree(watched)
    r = case.again()
    assert_refused(r, *words)
    assert tree(watched) == before


def other_kind(case: Case, folder: Path) -> None:
    """An output of another kind: an export for what writes corpora, a corpus for the rest."""
    from tage_data.exports.conll import export_conll

    if case.command.output == "export":
        small_corpus(folder)
    else:
        export_conll([make(1)], folder)


# Faults of the output, for every command.
OUTPUT_FAULTS = ["read-only parent", "output is a file", "output is a symlink loop", "output is not ours",
                 "output is another kind", "output holds the input", "output is the input"]


@pytest.mark.parametrize("fault", OUTPUT_FAULTS)
@pytest.mark.parametrize("command", COMMANDS, ids=str)
def test_output_faults(command, fault, sources, tmp_path, tage):
    case = prepared(command, sources, tmp_path, tage)
    if fault == "read-only parent":
        case.out.parent.chmod(0o555)
        try:
            with unprivileged():
                expect_refusal(case)
        finally:
            case.out.parent.chmod(0o755)
        return
    if fault == "output is a file":
        case.out = case.out.with_name("notes.txt")
        case.out.write_text("precious")
    elif fault == "output is a symlink loop":
        case.out = case.out.with_name("loop")
        case.out.symlink_to("loop")
    elif fault == "output is not ours":
        case.out = case.out.with_name("mine")
        case.out.mkdir()
        (case.out / "precious.txt").write_text("precious")
    elif fault == "output is another kind":
        case.out = case.out.with_name("other")
        other_kind(case, case.out)
    elif fault == "output holds the input":
        moved = case.out / "input-inside"
        shutil.move(case.inp, moved)
        if command.name == "merge":
            shutil.move(case.inp.with_name(case.inp.name + "-b"), moved.with_name(moved.name + "-b"))
        case.inp = moved
    elif fault == "output is the input":
        case.out = case.command.input_path(case.inp)
        expect_refusal(case, watched=case.inp.parent)
        return
    expect_refusal(case)


# Faults of the input: every source kind, and the canonical corpus in more ways.
def _loop(p: Path) -> None:
    if p.is_dir():
        shutil.rmtree(p)
    else:
        p.unlink()
    p.symlink_to(p.name)


def _unreadable(p: Path) -> None:
    p.chmod(0)


def _member(case: Case) -> Path:
    return case.inp / read_manifest(case.inp).files[0].path


def _huge_integer(case: Case) -> None:
    member = _member(case)
    lines = member.read_text(encoding="utf-8").splitlines(keepends=True)
    lines[0] = lines[0].replace('"end":5', f'"end":{2 ** 64}', 1)
    member.write_text("".join(lines), encoding="utf-8")


def _member_is_a_directory(case: Case) -> None:
    member = _member(case)
    member.unlink()
    member.mkdir()


def _manifest_outside(case: Case) -> None:
    secret = case.root / "secret.jsonl"
    secret.write_text(dump_instruction(make(99)) + "\n", encoding="utf-8")
    m = json.loads((case.inp / MANIFEST).read_text())
    m["files"].append({"path": "../../secret.jsonl", "sha256": "0" * 64, "instructions": 1, "split": "train"})
    (case.inp / MANIFEST).write_text(json.dumps(m))


CORPUS_FAULTS: dict[str, tuple[Callable[[Case], None], bool]] = {  # name: (break it, needs file modes)
    "member unreadable": (lambda c: _unreadable(_member(c)), True),
    "manifest unreadable": (lambda c: _unreadable(c.inp / MANIFEST), True),
    "manifest not JSON": (lambda c: (c.inp / MANIFEST).write_text("{\n  \"name\": "), False),
    "member is a directory": (_member_is_a_directory, False),
    "member is a symlink loop": (lambda c: _loop(_member(c)), False),
    "huge integer": (_huge_integer, False),
    "manifest lists a file outside": (_manifest_outside, False),
}


@pytest.mark.parametrize("fault", sorted(CORPUS_FAULTS))
@pytest.mark.parametrize("command", CORPUS_READERS, ids=str)
def test_corpus_input_faults(command, fault, sources, tmp_path, tage):
    case = prepared(command, sources, tmp_path, tage)
    brk, needs_modes = CORPUS_FAULTS[fault]
    brk(case)
    with unprivileged() if needs_modes else contextlib.nullcontext():
        expect_refusal(case)


INPUT_FAULTS = ["input is a symlink loop", "input is /dev/zero", "input is empty"]


@pytest.mark.parametrize("fault", INPUT_FAULTS)
@pytest.mark.parametrize("command", COMMANDS, ids=str)
def test_input_faults(command, fault, sources, tmp_path, tage):
    case = prepared(command, sources, tmp_path, tage)
    if fault == "input is a symlink loop":
        _loop(command.input_path(case.inp))
    elif fault == "input is /dev/zero":
        if not Path("/dev/zero").exists():
            pytest.skip("no /dev/zero")
        case.inp = Path("/dev/zero")
        case.command = Command(command.name, "dev", command.argv, command.output)  # input_path: itself
    elif fault == "input is empty":
        empty = sources / f"empty-{command.source}"
        if command.source == "alfred":
            (case.inp / "annotations.jsonl").write_text("", encoding="utf-8")
        elif command.source == "huric":
            for p in case.inp.rglob("*.hrc"):
                p.unlink()
        elif empty.exists():
            shutil.rmtree(case.inp)
            shutil.copytree(empty, case.inp)
            if command.name == "merge":
                b = case.inp.with_name(case.inp.name + "-b")
                shutil.rmtree(b)
                shutil.copytree(empty, b)
        else:
            pytest.skip(f"{command.source} has no empty form (an hf-hub export of nothing is refused)")
    with memory_capped():
        expect_refusal(case)


def test_release_input_faults(sources, tmp_path, tage):
    case = prepared(COMMANDS[0], sources, tmp_path, tage)
    csv_file = case.inp / "train.csv"
    for header in ("input,tage_output,tage_output\n", "input,input,tage_output,seq2seq_output\n",
                   "input,tage_output,seq2seq_output,input\n"):
        csv_file.write_text(header + ROWS, encoding="utf-8")
        expect_refusal(case, "train.csv:1")
    csv_file.unlink()
    csv_file.mkdir()
    expect_refusal(case, "train.csv")
    csv_file.rmdir()
    csv_file.write_text(HEADER + ROWS, encoding="utf-8")
    _unreadable(csv_file)
    with unprivileged():
        expect_refusal(case, "train.csv", "Permission denied")


def test_a_huric_file_past_the_size_limit_is_refused_not_parsed(sources, tmp_path, tage):
    """A 50 MB HuRIC file took 85 s and 2.4 GB: a file past the stated limit is a problem of its own."""
    from tage_data.converters.huric_xml import MAX_HRC_BYTES

    case = prepared(COMMANDS[1], sources, tmp_path, tage)
    files = sorted(case.inp.rglob("*.hrc"))
    for p in files[1:]:
        p.unlink()
    data = files[0].read_bytes()
    padded = data.replace(b"<command", b"<!--" + b" " * MAX_HRC_BYTES + b"-->\n<command", 1)
    assert padded != data
    files[0].write_bytes(padded)
    expect_refusal(case, files[0].name, "limit")


def test_a_line_past_the_limit_is_refused_with_file_and_line(tmp_path, tage):
    from tage_data.corpus import MAX_LINE_BYTES

    p = tmp_path / "big.jsonl"
    with open(p, "wb") as f:
        f.write(dump_instruction(make(1)).encode() + b"\n")
        f.write(b" " * (MAX_LINE_BYTES + 1) + b"\n")
    with pytest.raises(InputError) as e:
        list(iter_lines(p))
    assert (e.value.file, e.value.line) == (str(p), 2) and "MiB" in e.value.message
    r = tage("export", "conll", p, "-o", tmp_path / "out")
    assert_refused(r, "big.jsonl:2")
    assert not (tmp_path / "out").exists()
    alfred = tmp_path / "annotations.jsonl"
    with open(alfred, "wb") as f:
        f.write((FIXTURES / "alfred" / "annotations.jsonl").read_bytes().splitlines(keepends=True)[0])
        f.write(b" " * (MAX_LINE_BYTES + 1) + b"\n")
    r = tage("import", "alfred", alfred, "-o", tmp_path / "out")
    assert_refused(r, "annotations.jsonl:2")


def test_a_device_is_refused_as_an_input(tmp_path):
    if not Path("/dev/zero").exists():
        pytest.skip("no /dev/zero")
    with memory_capped(), pytest.raises(InputError, match="not a regular file"):
        list(iter_lines(Path("/dev/zero")))


# --- killed midway --------------------------------------------------------------------------------------------

def _leftovers(out: Path) -> list[Path]:
    return [p for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.")]


@pytest.mark.parametrize("argv, size", [(lambda i, o: ["export", "conll", i, "-o", o], 20_000),
                                        (lambda i, o: ["import", "tage-release", i, "-o", o], 4_000)],
                         ids=["export conll", "import tage-release"])
def test_a_run_killed_midway_leaves_the_old_output_and_the_next_run_clears_its_temp_folder(argv, size, tmp_path):
    if argv(Path("i"), Path("o"))[0] == "export":
        inp = tmp_path / "big"
        write_corpus(inp, (make(i) for i in range(size)), name="big")
    else:
        inp = tmp_path / "rel"
        inp.mkdir()
        (inp / "train.csv").write_text(HEADER + ROWS * (size // 2), encoding="utf-8")
    small = tmp_path / "small"
    if argv(Path("i"), Path("o"))[0] == "export":
        small_corpus(small)
    else:
        small.mkdir()
        (small / "train.csv").write_text(HEADER + ROWS, encoding="utf-8")
    out = tmp_path / "out" / "OUT"
    out.parent.mkdir()
    cmd = [sys.executable, "-m", "tage_data"]
    subprocess.run([*cmd, *map(str, argv(small, out))], check=True, capture_output=True)
    before = tree(out)
    proc = subprocess.Popen([*cmd, *map(str, argv(inp, out))], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while not _leftovers(out) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.002)
    assert proc.poll() is None, "the command ended before its temp folder was seen: make the input larger"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert tree(out) == before
    assert len(_leftovers(out)) == 1  # what the killed run left ...
    r = subprocess.run([*cmd, *map(str, argv(small, out))], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert _leftovers(out) == []  # ... the next run removes


# --- the measured cases ---------------------------------------------------------------------------------------

def test_split_or_ground_into_the_folder_of_its_own_input_is_refused(tmp_path, tage):
    """Measured: `tage split DIR/dev.jsonl -o DIR` and `tage ground DIR/train.jsonl -o DIR` replaced DIR."""
    corpus = small_corpus(tmp_path / "DIR")
    before = tree(corpus)
    assert_refused(tage("split", corpus / "dev.jsonl", "--ratios", "1,1", "-o", corpus), "input")
    assert_refused(tage("ground", corpus / "train.jsonl", "--vocabulary", "alfred-objects", "-o", corpus))
    assert_refused(tage("split", corpus, "-o", corpus), "input")
    assert tree(corpus) == before


def test_ground_into_the_folder_of_its_input_is_refused_by_the_writer_itself(tmp_path):
    """No command can bypass the guard: ground_corpus does not name its input to the writer, and is refused
    still, because the writer sees that what it read lies inside the output."""
    from tage_data.regrounding import ground_corpus

    corpus = small_corpus(tmp_path / "DIR")
    before = tree(corpus)
    with pytest.raises(InputError, match="read"):
        ground_corpus(corpus / "train.jsonl", "alfred-objects", corpus)
    assert tree(corpus) == before


def test_export_tage_release_replaces_only_its_own_exports_and_whole(tmp_path, tage):
    """Measured: it replaced DIR/train.csv in any folder (a copy of the release's data/ lost 1,177 rows), added
    CSVs into a canonical corpus folder, and left the CSVs of splits the new corpus lacks."""
    data = tmp_path / "data"
    data.mkdir()
    (data / "train.csv").write_text(HEADER + ROWS, encoding="utf-8")
    corpus = small_corpus(tmp_path / "c")
    for out in (data, small_corpus(tmp_path / "another")):
        before = tree(out)
        assert_refused(tage("export", "tage-release", corpus, "-o", out), "refusing to replace")
        assert tree(out) == before
    out = tmp_path / "release"
    assert tage("export", "tage-release", corpus, "-o", out).code == 0
    assert sorted(p.name for p in out.iterdir()) == ["dev.csv", "export.json", "test.csv", "train.csv"]
    only_train = tmp_path / "train-only"
    write_corpus(only_train, [make(1)], name="t")
    assert tage("export", "tage-release", only_train, "-o", out).code == 0
    assert sorted(p.name for p in out.iterdir()) == ["export.json", "train.csv"]  # no stale dev.csv, test.csv


def test_an_empty_import_does_not_replace_a_full_corpus_unless_asked(tmp_path, tage):
    """Measured: importing a header-only CSV replaced a good 1,942-instruction corpus with an empty one, exit 0."""
    rel = tmp_path / "rel"
    rel.mkdir()
    (rel / "train.csv").write_text(HEADER + ROWS, encoding="utf-8")
    out = tmp_path / "out"
    assert tage("import", "tage-release", rel, "-o", out).code == 0
    before = tree(out)
    (rel / "train.csv").write_text(HEADER, encoding="utf-8")
    assert_refused(tage("import", "tage-release", rel, "-o", out), "no instructions", "--allow-empty")
    assert tree(out) == before
    r = tage("import", "tage-release", rel, "-o", out, "--allow-empty")
    assert r.code == 0, r.err
    assert read_instructions(out) == []
    corpus = small_corpus(tmp_path / "c")
    assert tage("export", "conll", corpus, "-o", tmp_path / "conll").code == 0
    empty = tmp_path / "e"
    write_corpus(empty, [], name="e")
    assert_refused(tage("export", "conll", empty, "-o", tmp_path / "conll"), "--allow-empty")
    assert tage("export", "conll", empty, "-o", tmp_path / "conll", "--allow-empty").code == 0


def test_every_writing_command_offers_allow_empty(tage):
    for argv in (["import", "tage-release"], ["import", "huric"], ["import", "alfred"], ["import", "spacy"],
                 ["import", "hf-datasets"], ["import", "hf-hub"], ["export", "tage-release"], ["export", "conll"],
                 ["export", "seq2seq"], ["export", "spacy"], ["export", "hf-datasets"]):
        r = tage(*argv, "--help")
        assert "--allow-empty" in r.out, argv


# --- split: every check before the swap, the report inside it ---------------------------------------------------

def test_split_checks_that_the_corpus_did_not_change_before_the_swap(tmp_path, monkeypatch):
    """Measured: the check came after the swap, so the good output was already replaced."""
    from tage_data.splitting import SplitOptions, parse_split_spec, pipeline, split_corpus

    corpus = small_corpus(tmp_path / "c")
    out = tmp_path / "out"
    options = SplitOptions(spec=parse_split_spec("0.6,0.2,0.2"))
    split_corpus(corpus, out, options)
    before = tree(out)
    real = pipeline.split_features

    def shrink_meanwhile(*args, **kwargs):
        member = corpus / "train.jsonl"
        member.write_text("".join(member.read_text().splitlines(keepends=True)[1:]))
        return real(*args, **kwargs)

    monkeypatch.setattr(pipeline, "split_features", shrink_meanwhile)
    with pytest.raises(TageError, match="changed while it was being split"):
        split_corpus(corpus, out, options)
    assert tree(out) == before and _leftovers(out) == []


def test_split_report_is_written_inside_the_swap(tmp_path, monkeypatch):
    from tage_data.splitting import REPORT_FILE, SplitOptions, parse_split_spec, pipeline, split_corpus

    corpus = small_corpus(tmp_path / "c")
    out = tmp_path / "out"
    options = SplitOptions(spec=parse_split_spec("0.6,0.2,0.2"))
    split_corpus(corpus, out, options)
    assert (out / REPORT_FILE).stat().st_mode & 0o777 == (out / MANIFEST).stat().st_mode & 0o777
    before = tree(out.parent)

    def no_report(report):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pipeline, "_portable", no_report)
    with pytest.raises(TageError, match="No space left"):
        split_corpus(corpus, out, options)
    assert tree(out.parent) == before


# --- the swap itself ------------------------------------------------------------------------------------------

def _save(folder: Path, text: str) -> None:
    with atomic_directory(folder) as tmp:
        (tmp / "data.txt").write_text(text)


def test_the_swap_keeps_the_target_mode(tmp_path):
    folder = tmp_path / "q"
    _save(folder, "1")
    folder.chmod(0o750)
    _save(folder, "2")
    assert folder.stat().st_mode & 0o7777 == 0o750 and (folder / "data.txt").read_text() == "2"
    umask = os.umask(0o022)
    os.umask(umask)
    _save(tmp_path / "new", "x")
    assert (tmp_path / "new").stat().st_mode & 0o777 == 0o777 & ~umask


def test_saving_a_read_only_folder_in_a_writable_parent_succeeds_and_stays_read_only(tmp_path):
    """Measured in the annotator: the swap succeeded, removing the old copy failed, so it said SAVE FAILED,
    changed the folder's mode to 755, left .q.old, and every later save failed."""
    folder = tmp_path / "q"
    _save(folder, "1")
    folder.chmod(0o555)
    try:
        with unprivileged():
            for text in ("2", "3"):
                _save(folder, text)
                assert (folder / "data.txt").read_text() == text
                assert folder.stat().st_mode & 0o7777 == 0o555
                assert sorted(p.name for p in tmp_path.iterdir()) == ["q"]
    finally:
        folder.chmod(0o755)


def test_a_failure_after_the_swap_is_a_warning_never_a_failed_save(tmp_path, monkeypatch, caplog):
    from tage_data import atomic

    folder = tmp_path / "q"
    _save(folder, "1")
    real = atomic._remove_tree

    def cannot_remove(path, *a, **k):
        if path.name == ".q.old":
            raise PermissionError(13, "Permission denied", str(path))
        return real(path, *a, **k)

    monkeypatch.setattr(atomic, "_remove_tree", cannot_remove)
    with caplog.at_level(logging.WARNING, logger="tage_data"):
        _save(folder, "2")  # no exception: the new version is in place
    assert (folder / "data.txt").read_text() == "2"
    assert any(".q.old" in r.getMessage() and "Permission denied" in r.getMessage() for r in caplog.records)
    monkeypatch.setattr(atomic, "_remove_tree", real)
    _save(folder, "3")  # and the next save works, clearing what was left
    assert (folder / "data.txt").read_text() == "3"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["q"]


def test_only_temp_folders_of_runs_that_are_gone_are_removed(tmp_path):
    folder = tmp_path / "q"
    _save(folder, "1")
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    ours = tmp_path / f".q.tage-{dead.pid}-0a1b2c3d.tmp"
    live = tmp_path / f".q.tage-{os.getppid()}-0a1b2c3d.tmp"  # a process that runs
    mine = tmp_path / ".q.precious.tmp"  # not a name of ours
    for p in (ours, live, mine):
        p.mkdir()
        (p / "x").write_text("x")
    _save(folder, "2")
    assert not ours.exists() and live.exists() and mine.exists()


def test_a_folder_where_an_export_file_goes_does_not_leave_a_mix(tmp_path, tage):
    """Measured: with dev.csv made a directory, `tage export tage-release` tracebacked after train.csv had been
    replaced. The export is one folder swapped in whole: no traceback, and no file of the old export survives."""
    corpus = small_corpus(tmp_path / "c")
    out = tmp_path / "release"
    assert tage("export", "tage-release", corpus, "-o", out).code == 0
    (out / "dev.csv").unlink()
    (out / "dev.csv").mkdir()
    (out / "dev.csv" / "stray.txt").write_text("x")
    write_corpus(tmp_path / "c2", [make(i, ["train", "dev"][i % 2]) for i in range(4)], name="c2")
    r = tage("export", "tage-release", tmp_path / "c2", "-o", out)
    assert r.code == 0 and "Traceback" not in r.err, r.err
    assert sorted(p.name for p in out.iterdir()) == ["dev.csv", "export.json", "train.csv"]
    assert (out / "dev.csv").is_file() and len((out / "dev.csv").read_text().splitlines()) == 3
    assert _leftovers(out) == []


def test_a_command_writing_a_read_only_output_folder_keeps_it_read_only(tmp_path, tage):
    corpus = small_corpus(tmp_path / "c")
    out = tmp_path / "conll"
    assert tage("export", "conll", corpus, "-o", out).code == 0
    out.chmod(0o555)
    try:
        with unprivileged():
            r = tage("export", "conll", corpus, "-o", out)
            assert r.code == 0 and r.err.count("✘") == 0, r.err
        assert out.stat().st_mode & 0o7777 == 0o555 and _leftovers(out) == []
    finally:
        out.chmod(0o755)

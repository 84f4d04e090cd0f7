"""`tage preannotate`: suggestions for the todo instructions only, resumable, one atomic write, under torchrun too."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")
torch.set_num_threads(1)

from test_model import SAMPLES, overfitted  # noqa: E402, F401  (the ten samples; a model folder that parses them exactly)
from tage_data.corpus import iter_records, read_manifest, write_corpus  # noqa: E402
from tage_data.errors import InputError  # noqa: E402
from tage_data.model import Instruction, Status  # noqa: E402
from tage_data.suggestions import (SuggestionLayer, SuggestionModel,  # noqa: E402
                                   with_suggestions)
from tage_model.checkpoint import weights_sha256  # noqa: E402
from tage_model.predict import Parser  # noqa: E402
from tage_model.preannotate import preannotate, scratch_folder  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OTHER = SuggestionModel(name="old-model", sha256="f" * 64)


@pytest.fixture
def model_dir(overfitted) -> Path:
    return overfitted


def _queue(folder: Path, model_dir: Path | None = None) -> Path:
    """Twenty instructions in two splits: todo ones without annotation, others in every other status, one
    todo carrying an older model's suggestions, one already carrying this model's, one with no tokens."""
    items = []
    statuses = [Status.todo, Status.todo, Status.done, Status.in_progress, Status.needs_review]
    for i, s in enumerate(SAMPLES * 2):
        status = statuses[i % len(statuses)]
        ins = s.model_copy(update={"id": f"q/{i:02d}", "split": "train" if i < 14 else "dev", "status": status,
                                   "tasks": () if status is Status.todo else s.tasks,
                                   "grounding": () if status is Status.todo else s.grounding})
        items.append(ins)
    items[0] = with_suggestions(items[0], SuggestionLayer(model=OTHER, score=0.2))
    if model_dir is not None:  # already suggested by this model: left as it is, even if its layer looks odd
        mine = Parser.from_pretrained(model_dir).identity()
        items[1] = with_suggestions(items[1], SuggestionLayer(model=mine, score=0.123))
    items.append(Instruction(id="q/empty", text="", tokens=(), split="dev"))
    write_corpus(folder, items, name="queue", license="CC0-1.0", description="a test queue")
    return folder


def _read(folder: Path) -> dict[str, Instruction]:
    return {r.instruction.id: r.instruction for r in iter_records(folder)}


def test_only_todo_instructions_get_suggestions_and_a_rerun_skips_them(model_dir, tmp_path):
    queue = _queue(tmp_path / "queue", model_dir)
    before = _read(queue)
    report = preannotate(queue, model_dir, tmp_path / "out", progress=False, batch_size=4, checkpoint_every=3)
    after = _read(tmp_path / "out")
    assert list(after) == list(before)  # same instructions, same order
    todo = [i for i, ins in before.items() if ins.status is Status.todo]
    assert report.instructions == 21 and report.todo == len(todo) == 9
    assert (report.already, report.empty, report.other_status) == (1, 1, 12)
    assert report.suggested == 7 and report.processes == 1 and report.per_second > 0
    sha = weights_sha256(model_dir)
    parser = Parser.from_pretrained(model_dir)
    for i, ins in after.items():
        layer = ins.suggestions
        if before[i].status is not Status.todo or i in ("q/01", "q/empty"):
            assert ins == before[i], i  # untouched, layer and all
            continue
        assert layer.model.sha256 == sha and layer.model.name == "tage-model:run/best"
        assert ins.tasks == before[i].tasks == () and ins.status is Status.todo  # suggestions are not annotations
        assert layer == parser.parse_scored([ins.text], [ins.id])[0][1]
    assert after["q/00"].suggestions.model.sha256 == sha  # the older model's layer was replaced
    manifest = read_manifest(tmp_path / "out")
    assert [f.path for f in manifest.files] == [f.path for f in read_manifest(queue).files]
    assert manifest.license == "CC0-1.0" and manifest.description == "a test queue" and manifest.name == "queue"
    assert not scratch_folder(tmp_path / "out").exists()

    again = preannotate(tmp_path / "out", model_dir, tmp_path / "again", progress=False)
    assert again.suggested == 0 and again.already == 8 and _read(tmp_path / "again") == after
    with pytest.raises(InputError, match="the output is the input"):  # refused before any parsing
        preannotate(tmp_path / "out", model_dir, tmp_path / "out", progress=False)
    assert not scratch_folder(tmp_path / "out").exists()


def test_a_stopped_run_resumes_where_it_stopped(model_dir, tmp_path, monkeypatch):
    queue = _queue(tmp_path / "queue")
    clean = preannotate(queue, model_dir, tmp_path / "clean", progress=False, checkpoint_every=2)
    assert clean.suggested == 8

    calls = {"n": 0}
    real = Parser.parse_scored

    def stops_on_the_third_chunk(self, *a, **kw):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(self, *a, **kw)

    monkeypatch.setattr(Parser, "parse_scored", stops_on_the_third_chunk)
    with pytest.raises(KeyboardInterrupt):
        preannotate(queue, model_dir, tmp_path / "out", progress=False, checkpoint_every=2)
    assert not (tmp_path / "out").exists()  # nothing half-written
    scratch = scratch_folder(tmp_path / "out")
    [part] = list(scratch.glob("part-*.jsonl"))
    with open(part, "a", encoding="utf-8") as f:
        f.write('{"i": 3, "id": "q/03", "sugg')  # a line cut short by a kill
    monkeypatch.setattr(Parser, "parse_scored", real)
    resumed = preannotate(queue, model_dir, tmp_path / "out", progress=False, checkpoint_every=2)
    assert (resumed.resumed, resumed.suggested) == (4, 4)
    assert _read(tmp_path / "out") == _read(tmp_path / "clean")
    assert not scratch.exists()


def test_the_scratch_of_another_model_or_input_is_not_used(model_dir, tmp_path):
    queue = _queue(tmp_path / "queue")
    scratch = scratch_folder(tmp_path / "out")
    scratch.mkdir(parents=True)
    (scratch / "run.json").write_text(json.dumps({"model": "0" * 64, "corpus": "x"}))
    (scratch / "part-0-old.jsonl").write_text(json.dumps({"i": 0, "id": "q/00", "suggestions": {}}) + "\n")
    report = preannotate(queue, model_dir, tmp_path / "out", progress=False)
    assert report.resumed == 0 and report.suggested == 8


def test_preannotate_on_the_command_line(model_dir, tmp_path):
    queue = _queue(tmp_path / "queue")
    env = {"PYTHONPATH": str(ROOT), "HF_HUB_OFFLINE": "1", "PATH": "/usr/bin:/bin", "COLUMNS": "200"}
    run = [sys.executable, "-m", "tage_data.cli", "preannotate"]
    res = subprocess.run([*run, str(queue), "--model", str(model_dir), "-o", str(tmp_path / "out"), "--no-progress"],
                         capture_output=True, text=True, env=env, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "8 instructions suggested by tage-model:run/best" in res.stderr and "not calibrated" in res.stderr
    missing = subprocess.run([*run, str(tmp_path / "nothing"), "--model", str(model_dir), "-o", str(tmp_path / "x")],
                             capture_output=True, text=True, env=env, timeout=300)
    assert missing.returncode == 2 and "no such corpus" in missing.stderr and "Traceback" not in missing.stderr


def test_training_reads_a_preannotated_corpus(model_dir, tmp_path):
    """The loop: the annotated part of a pre-annotated queue trains the next model, which starts from the last."""
    from test_model import tiny_config
    from tage_model.train import train

    queue = _queue(tmp_path / "queue")
    preannotate(queue, model_dir, tmp_path / "out", progress=False)
    r = train(tiny_config(f"train.corpus={tmp_path / 'out'}", f"train.out={tmp_path / 'run'}", "train.statuses=done",
                          f"train.init_from={model_dir}", "model.dropout=0.0", "train.max_steps=1",
                          "train.progress=false"))
    assert r.steps == 1 and (tmp_path / "run" / "best" / "calibration.json").exists()


def test_two_processes_with_gloo_write_what_one_process_writes(model_dir, tmp_path):
    torchrun = shutil.which("torchrun", path=str(Path(sys.executable).parent)) or shutil.which("torchrun")
    if torchrun is None:
        pytest.skip("torchrun not found")
    queue = _queue(tmp_path / "queue")
    one = preannotate(queue, model_dir, tmp_path / "one", progress=False)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "HF_HUB_OFFLINE": "1", "OMP_NUM_THREADS": "1"}
    cmd = [torchrun, "--standalone", "--nproc_per_node=2", "-m", "tage_data.cli", "preannotate", str(queue),
           "--model", str(model_dir), "-o", str(tmp_path / "two"), "--no-progress", "--batch-size", "3"]
    start = time.monotonic()
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600, cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    assert res.stderr.count("instructions suggested by") == 1  # rank 0 reports, for both processes
    assert f"{one.suggested} instructions suggested" in res.stderr and "2 processes" in res.stderr
    one_out, two_out = _read(tmp_path / "one"), _read(tmp_path / "two")
    assert list(one_out) == list(two_out)
    for i in one_out:  # the same elements; scores may differ in the last digit (other batches, other sums)
        a, b = one_out[i].suggestions, two_out[i].suggestions
        assert (a is None) == (b is None), i
        if a is not None:
            assert [(t.span, t.type, [(x.span, x.type) for x in t.arguments]) for t in a.tasks] == \
                [(t.span, t.type, [(x.span, x.type) for x in t.arguments]) for t in b.tasks]
            assert [(c.span, c.label) for c in a.chunks] == [(c.span, c.label) for c in b.chunks]
            assert b.score == pytest.approx(a.score, abs=2e-4)
    assert not scratch_folder(tmp_path / "two").exists()
    print(f"two processes: {time.monotonic() - start:.1f} s")  # about 9 s on an idle 2-core machine

"""`tage evaluate` with the core alone: gold and predictions in every format the validator reads, errors a
user can cause as exit 2 with file:line, and no model package imported unless --model asks for one.
(Running --model or --confusion-png with their extra hidden is in test_extras.py.)"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tage_data.corpus import write_corpus, write_jsonl
from tage_data.evaluation import load_gold
from tage_data.model import Argument, GroundingLayer, Instruction, Span, Task

ROOT = Path(__file__).resolve().parents[1]
VOCAB = "tage-release@1"

# A release CSV as README "The formats" describes it (written for this test): 5 arguments in 4 tasks.
GOLD_CSV = (
    "input,tage_output,seq2seq_output\n"
    "go to the door,0 0 Motion; 3 3 Goal,\"motion : go , goal : door :door\"\n"
    "take the cup and put it on the table,0 0 Picking; 2 2 Theme | 4 4 Placing; 2 2 Theme; 8 8 Goal,"
    "\"picking : take , theme : cup :cup ; placing : put , theme : cup :cup , goal : table :table\"\n"
    "open the fridge,0 0 Opening; 2 2 Theme,\"opening : open , theme : fridge :fridge\"\n"
)
# A seq2seq model's output for it (no span column): one grounding wrong, one phrase wrong, one piece unreadable.
PRED_CSV = (
    "input,tage_output,seq2seq_output\n"
    "go to the door,,\"motion : go , goal : door :door\"\n"
    "take the cup and put it on the table,,"
    "\"picking : take , theme : cup :cup ; placing : put , theme : cup :unk , goal : tabel :table , goal table\"\n"
    "open the fridge,,\"opening : open , theme : fridge :fridge\"\n"
)


def _ins(id: str, text: str, tasks: list, grounding: dict[int, str], split: str | None = "test") -> Instruction:
    tokens = tuple(text.split())
    return Instruction(
        id=id, text=text, tokens=tokens, split=split,
        tasks=tuple(Task(span=Span(start=s, end=e), type=ty,
                         arguments=tuple(Argument(span=Span(start=a, end=b), type=at) for a, b, at in args))
                    for s, e, ty, args in tasks),
        grounding=(GroundingLayer(vocabulary=VOCAB, tags=tuple(f"B-{grounding[k]}" if k in grounding else "O"
                                                               for k in range(len(tokens)))),))


GOLD = [
    _ins("t/1", "pick up the cup", [(0, 1, "Picking", [(3, 3, "Theme")])], {3: "cup"}),
    _ins("t/2", "go to the kitchen", [(0, 0, "Motion", [(3, 3, "Goal")])], {3: "kitchen"}),
    _ins("t/3", "put the book on the table", [(0, 0, "Placing", [(2, 2, "Theme"), (5, 5, "Goal")])],
         {2: "book", 5: "table"}),
]
# One argument type wrong (Goal for Theme in t/3): 3 of 4 arguments right.
PRED = [GOLD[0], GOLD[1], _ins("t/3", "put the book on the table",
                                [(0, 0, "Placing", [(2, 2, "Goal"), (5, 5, "Goal")])], {2: "book", 5: "table"})]


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def _report(r) -> dict:
    assert r.code == 0, r.err
    return json.loads(r.out)


def test_core_import_pulls_in_no_model_package():
    code = ("import sys, tage_data, tage_data.cli, tage_data.scoring, tage_data.evaluation; "
            "sys.exit(sorted(m for m in ('tage_model', 'annotator', 'torch') if m in sys.modules) or 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr


def test_evaluate_pred_runs_with_torch_and_transformers_hidden(tmp_path):
    gold, pred = tmp_path / "gold.jsonl", tmp_path / "pred.jsonl"
    write_jsonl(gold, GOLD)
    write_jsonl(pred, list(reversed(PRED)))  # aligned by id
    code = ("import sys\n"
            "sys.modules['torch'] = None\n"
            "sys.modules['transformers'] = None\n"
            f"sys.argv = ['tage', 'evaluate', '--gold', {str(gold)!r}, '--pred', {str(pred)!r}, '--json']\n"
            "from tage_data.cli import main\n"
            "main()\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    report = json.loads(r.stdout)
    assert (report["strict"]["tp"], report["strict"]["pred"], report["strict"]["gold"]) == (3, 4, 4)
    assert report["span_exact"]["tasks"]["f1"] == 1.0


def test_gold_as_a_release_csv(tage, tmp_path):
    """Measured on main: `tage evaluate --gold test.csv` failed with 'not a valid instruction: Invalid JSON'."""
    gold = _write(tmp_path / "test.csv", GOLD_CSV)
    pred = _write(tmp_path / "pred.csv", PRED_CSV)
    report = _report(tage("evaluate", "--gold", gold, "--pred", pred, "--json"))
    # 4 of 5 gold arguments hit without grounding (one phrase wrong), 3 with; 6 predicted (one unreadable).
    assert (report["strict"]["tp"], report["strict"]["pred"], report["strict"]["gold"]) == (4, 6, 5)
    assert report["strict_grounded"]["tp"] == 3
    assert "span_exact" not in report  # a seq2seq column has no spans
    # The same CSV as gold and as predictions scores perfectly.
    same = _report(tage("evaluate", "--gold", gold, "--pred", gold, "--json"))
    assert same["f1"] == same["f1_grounded"] == 1.0


def test_every_format_on_both_sides(tage, tmp_path):
    """Canonical folder, .jsonl, release CSV, release folder: each as gold and as predictions, same score."""
    csv = _write(tmp_path / "release" / "data" / "test.csv", GOLD_CSV)
    _write(tmp_path / "release" / "data" / "train.csv", GOLD_CSV.splitlines()[0] + "\n" + GOLD_CSV.splitlines()[1] + "\n")
    gold_ins = load_gold(csv)
    assert [g.id for g in gold_ins] == ["tage-release/test/0001", "tage-release/test/0002", "tage-release/test/0003"]
    write_corpus(tmp_path / "corpus", load_gold(tmp_path / "release"), name="x")
    write_jsonl(tmp_path / "test.jsonl", gold_ins)
    forms = [tmp_path / "corpus", tmp_path / "test.jsonl", csv, tmp_path / "release"]
    for g in forms:
        for p in forms:
            report = _report(tage("evaluate", "--gold", g, "--pred", p, "--split", "test", "--json"))
            assert report["instructions"] == 3 and report["f1_grounded"] == 1.0, (g, p)
            assert ("span_exact" in report) == (p.suffix != ".csv" and p.name != "release"), (g, p)


def test_split_narrows_predictions_that_carry_it(tage, tmp_path):
    gold = tmp_path / "gold"
    write_corpus(gold, [*GOLD, GOLD[0].model_copy(update={"id": "d/1", "split": "dev"})], name="x")
    pred = tmp_path / "pred.jsonl"
    write_jsonl(pred, [*PRED, GOLD[0].model_copy(update={"id": "d/1", "split": "dev"})])
    assert _report(tage("evaluate", "--gold", gold, "--pred", pred, "--split", "test", "--json"))["instructions"] == 3
    # Predictions without splits are taken whole.
    write_jsonl(pred, [p.model_copy(update={"split": None}) for p in PRED])
    assert _report(tage("evaluate", "--gold", gold, "--pred", pred, "--split", "test", "--json"))["instructions"] == 3
    r = tage("evaluate", "--gold", gold, "--pred", pred, "--split", "tset")
    assert r.code == 2 and "no gold instructions of split 'tset'" in r.err and "dev, test" in r.err


@pytest.mark.parametrize("case", ["bad gold header", "bad pred line", "other text", "too few", "unknown layer",
                                  "duplicate id", "both kinds"])
def test_user_errors_exit_2_with_file_and_line(tage, tmp_path, case):
    gold = _write(tmp_path / "test.csv", GOLD_CSV)
    pred = _write(tmp_path / "pred.csv", PRED_CSV)
    extra: list[str] = []
    if case == "bad gold header":
        _write(gold, "input,output\ngo,0 0 Motion\n")
        expect = f"{gold}:1"
    elif case == "bad pred line":
        pred = tmp_path / "pred.jsonl"
        write_jsonl(pred, load_gold(gold))
        pred.write_text(pred.read_text().replace("\n", "\n{oops\n", 1))
        expect = f"{pred}:2"
    elif case == "other text":
        _write(pred, PRED_CSV.replace("open the fridge", "open the door"))
        expect = f"{pred}:4"
    elif case == "too few":
        _write(pred, "\n".join(PRED_CSV.splitlines()[:3]) + "\n")
        expect = "2 predictions for 3 gold"
    elif case == "unknown layer":
        extra = ["--vocab", "alfred-objects"]
        expect = "no grounding layer for 'alfred-objects'"
    elif case == "duplicate id":
        pred = tmp_path / "pred.jsonl"
        g = load_gold(gold)
        write_jsonl(pred, [g[0], g[1], g[1]])
        expect = f"{pred}:3"
    else:
        pred = tmp_path / "mixed"
        _write(pred / "test.csv", PRED_CSV)
        write_jsonl(pred / "test.jsonl", load_gold(gold))
        expect = "both release CSVs and canonical"
    r = tage("evaluate", "--gold", gold, "--pred", pred, *extra)
    assert r.code == 2, (r.out, r.err)
    assert expect in r.err and "Traceback" not in r.err + r.out


def test_option_errors(tage, tmp_path):
    gold = _write(tmp_path / "test.csv", GOLD_CSV)
    assert "exactly one of --pred FILE and --model DIR" in tage("evaluate", "--gold", gold).err
    r = tage("evaluate", "--gold", gold, "--pred", gold, "--save-predictions", tmp_path / "p.jsonl")
    assert r.code == 2 and "--save-predictions needs --model" in r.err
    r = tage("evaluate", "--gold", gold, "--model", tmp_path, "--precision", "half")
    assert r.code == 2 and "half" in r.err


def test_model_runs_through_the_registered_predictor(tage, tmp_path, monkeypatch):
    """--model asks tage_data.plugins for the `tage-model` predictor; nothing in tage_data names tage_model."""
    import tage_data.plugins

    calls = []

    def fake_predictor(model_dir, instructions, *, threads=0, precision="auto"):
        calls.append((Path(model_dir), len(instructions), threads, precision))
        return list(PRED), {"folder": str(model_dir), "encoder_dtype": "float32"}

    monkeypatch.setattr(tage_data.plugins, "predictor", lambda name="tage-model": fake_predictor)
    gold, saved = tmp_path / "gold.jsonl", tmp_path / "saved.jsonl"
    write_jsonl(gold, GOLD)
    report = _report(tage("evaluate", "--gold", gold, "--model", tmp_path / "m", "--json", "--threads", "2",
                          "--precision", "float32", "--save-predictions", saved))
    assert calls == [(tmp_path / "m", 3, 2, "float32")]
    assert report["model"] == {"folder": str(tmp_path / "m"), "encoder_dtype": "float32"}
    assert report["strict"]["tp"] == 3 and saved.read_text().count("\n") == 3

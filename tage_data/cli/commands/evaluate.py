"""``tage evaluate``: the paper's strict F1 (fixed scorer) and a span-exact score, as tables or JSON."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from .. import msg
from ..app import app


@app.command()
def evaluate(
    gold: Annotated[Path, typer.Option("--gold", "-g", help="Gold corpus folder or .jsonl.")],
    pred: Annotated[Path | None, typer.Option("--pred", "-p", help="Predictions: canonical .jsonl/corpus (by id or order) or release CSV (by order).")] = None,
    model: Annotated[Path | None, typer.Option("--model", "-m", help="A trained model folder: predict the gold texts first.")] = None,
    split: Annotated[str | None, typer.Option(help="Only gold instructions of this split (e.g. test).")] = None,
    vocabulary: Annotated[str, typer.Option(help="Grounding layer to score.")] = "tage-release@1",
    as_json: Annotated[bool, typer.Option("--json", help="Print the full report as JSON on stdout.")] = False,
    per_type: Annotated[bool, typer.Option(help="Show per task / argument type tables.")] = True,
    confusion_png: Annotated[Path | None, typer.Option("--confusion-png", help="Also write the task-type confusion matrix as PNG.")] = None,
    save_predictions: Annotated[Path | None, typer.Option(help="With --model: write the predictions (.jsonl).")] = None,
    threads: Annotated[int, typer.Option(help="With --model: CPU threads (0: torch's default, one per core).")] = 0,
    precision: Annotated[str, typer.Option(help="With --model: encoder precision, auto, float32 or bfloat16 (see `tage predict --help`).")] = "auto",
) -> None:
    """Score predictions against gold. Give --pred FILE, or --model DIR to run a model on the gold texts."""
    from tage_model import evaluate as ev

    if (pred is None) == (model is None):
        msg.fail("give exactly one of --pred FILE and --model DIR")
    gold_list = ev.load_gold(gold, split)
    run = None
    if model is not None:
        rows, run = _model_rows(model, gold_list, vocabulary, save_predictions, threads, precision)
    else:
        rows = ev.prediction_rows(gold_list, pred, vocabulary)
    scores = ev.evaluate_rows(gold_list, rows, vocabulary)
    if confusion_png:
        ev.confusion_png(scores, confusion_png)
        msg.good(f"confusion matrix written to {confusion_png}")
    if as_json:
        report = scores.as_dict()
        if run is not None:
            report["model"] = run
        sys.stdout.write(json.dumps(report, indent=2) + "\n")
    else:
        ev.render(scores, msg.console, per_type=per_type)


def _model_rows(model: Path, gold_list, vocabulary: str, save: Path | None, threads: int, precision: str):
    from tage_data.corpus import write_jsonl
    from tage_model.predict import Parser
    from tage_model.scoring import row_from_instruction

    parser = Parser.from_pretrained(model, threads=threads, precision=precision)
    preds = parser.parse_instructions(gold_list)
    if save:
        write_jsonl(save, preds)
        msg.good(f"{len(preds)} predictions written to {save}")
    run = {"folder": str(model), "encoder_dtype": str(parser.encoder_dtype).removeprefix("torch.")}
    return [row_from_instruction(p, vocabulary) for p in preds], run

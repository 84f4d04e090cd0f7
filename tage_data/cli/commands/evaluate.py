"""``tage evaluate``: the paper's strict F1 (fixed scorer) and a span-exact score, as tables or JSON.

Scoring needs only the core; ``--model`` runs the registered ``tage.predictors`` entry point ``tage-model``
(the ``model`` extra), so this module never imports a model package."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from .. import msg
from ..app import app
from ..options import DEFAULT_VOCABULARY, Precision, vocabulary_option

FORMATS = "a corpus folder or .jsonl, a release CSV or a release folder"


@app.command()
def evaluate(
    gold: Annotated[Path, typer.Option("--gold", "-g", help=f"Gold: {FORMATS}.")],
    pred: Annotated[Path | None, typer.Option("--pred", "-p", help=f"Predictions: {FORMATS}. Canonical ones are "
                                              "aligned by id (else by order), release CSVs by order (their seq2seq column is scored).")] = None,
    model: Annotated[Path | None, typer.Option("--model", "-m", help="A trained model folder: predict the gold texts first.")] = None,
    split: Annotated[str | None, typer.Option(help="Only instructions of this split (e.g. test).")] = None,
    vocabulary: Annotated[str, vocabulary_option("Detector vocabulary of the grounding layer to score.")] = DEFAULT_VOCABULARY,
    as_json: Annotated[bool, typer.Option("--json", help="Print the full report as JSON on stdout.")] = False,
    per_type: Annotated[bool, typer.Option(help="Show per task / argument type tables.")] = True,
    confusion_png: Annotated[Path | None, typer.Option("--confusion-png", help="Also write the task-type confusion matrix as PNG (the plot extra).")] = None,
    save_predictions: Annotated[Path | None, typer.Option(help="With --model: write the predictions (.jsonl).")] = None,
    threads: Annotated[int, typer.Option(help="With --model: CPU threads (0: torch's default, one per core).")] = 0,
    precision: Annotated[Precision, typer.Option(help="With --model: encoder precision (see `tage predict --help`).")] = Precision.auto,
) -> None:
    """Score predictions against gold. Give --pred FILE, or --model DIR to run a model on the gold texts."""
    from ... import evaluation as ev
    from ... import plugins
    from ...extras import require

    if (pred is None) == (model is None):
        msg.fail("give exactly one of --pred FILE and --model DIR")
    if save_predictions is not None and model is None:
        msg.fail("--save-predictions needs --model", fix="drop --save-predictions: --pred is already a file")
    if confusion_png is not None:
        require("plot", "--confusion-png")  # before a model runs for minutes
    predict = plugins.predictor("tage-model") if model is not None else None  # a missing extra: say so first
    gold_list = ev.load_gold(gold, split, vocabulary)
    run = None
    if predict is not None:
        rows, run = _model_rows(predict, model, gold_list, vocabulary, save_predictions, threads, precision)
    else:
        rows = ev.prediction_rows(gold_list, pred, vocabulary, split)
    scores = ev.evaluate_rows(gold_list, rows, vocabulary)
    if confusion_png is not None:
        ev.confusion_png(scores, confusion_png)
        msg.good(f"confusion matrix written to {confusion_png}")
    if as_json:
        report = scores.as_dict()
        if run is not None:
            report["model"] = run
        sys.stdout.write(json.dumps(report, indent=2) + "\n")
    else:
        ev.render(scores, msg.console, per_type=per_type)


def _model_rows(predict, model: Path, gold_list, vocabulary: str, save: Path | None, threads: int,
                precision: Precision):
    """The model's predictions for the gold texts as scorer rows, and the run info (folder, encoder dtype)."""
    from ...corpus import write_jsonl
    from ...scoring import row_from_instruction

    preds, run = predict(model, gold_list, threads=threads, precision=precision.value)
    if save is not None:
        write_jsonl(save, preds)
        msg.good(f"{len(preds)} predictions written to {save}")
    return [row_from_instruction(p, vocabulary) for p in preds], run

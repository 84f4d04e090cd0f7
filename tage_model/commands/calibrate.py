"""``tage calibrate``: fit the temperatures of a trained model's confidence scores on a dev split."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from tage_data.cli import msg
from tage_data.cli.app import app
from tage_data.cli.options import split_names
from tage_data.extras import require


@app.command()
def calibrate(
    model: Annotated[Path, typer.Option("--model", "-m", help="A trained model folder (e.g. runs/tage/best).")],
    corpus: Annotated[Path, typer.Option("--corpus", help="The corpus holding the dev split (folder or .jsonl).")],
    split: Annotated[str, typer.Option(help="The split to fit on (never the test split you report on).")] = "dev",
    statuses: Annotated[list[str] | None, typer.Option(help="Only instructions of these statuses (comma list; default: all).")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the calibration as JSON.")] = False,
) -> None:
    """Fit one temperature each for task, argument and grounding-chunk scores (temperature scaling: the log loss
    of the scores against whether each element is right) and store them in the model folder (calibration.json).
    `tage train` does this itself at the end of a run; this command is for models trained before, or another dev split."""
    require("model", "tage calibrate")
    from tage_data.errors import InputError
    from tage_data.corpus import iter_records
    from tage_model.calibration import KINDS, calibrate as fit, save_calibration
    from tage_model.config import statuses_of
    from tage_model.predict import Parser

    wanted = statuses_of(",".join(split_names(statuses)), "--statuses")
    gold = [r.instruction for r in iter_records(corpus)
            if r.instruction.split == split and (wanted is None or r.instruction.status in wanted)]
    if not gold:
        raise InputError(f"no instructions of split {split!r}" + (" with those statuses" if wanted else ""),
                         file=str(corpus), fix="check --split (and --statuses) with `tage stats`")
    parser = Parser.from_pretrained(model, precision="float32")
    parser.calibration = None  # fitted from the raw distributions, whatever was stored before
    cal = fit(parser, gold, corpus=str(corpus), split=split)
    path = save_calibration(model, cal)
    if json_out:
        sys.stdout.write(cal.to_json())
        return
    from rich.table import Table

    table = Table(title=f"calibration on {split} ({len(gold)} instructions)", title_justify="left")
    for column in ("scores of", "elements", "temperature", "ECE before", "ECE after"):
        table.add_column(column, justify="left" if column == "scores of" else "right")
    temps = cal.temperatures
    for kind in KINDS:
        table.add_row(kind, str(cal.elements[kind]), f"{getattr(temps, kind):.3f}",
                      f"{cal.ece_before[kind]:.3f}", f"{cal.ece_after[kind]:.3f}")
    table.add_row("all", str(sum(cal.elements.values())), "", f"{cal.ece_before['all']:.3f}", f"{cal.ece_after['all']:.3f}")
    msg.console.print(table)
    msg.good(f"written to {path}")

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from .. import msg
from ..app import app
from ..options import DEFAULT_VOCABULARY, vocabulary_option


@app.command()
def agree(
    corpora: Annotated[list[Path], typer.Argument(help="Two or more annotators' copies of one queue (folders or .jsonl).")],
    names: Annotated[str | None, typer.Option(help="Their names, comma-separated (default: the annotator each "
                                              "queue was assigned to, else the folder name).")] = None,
    vocabulary: Annotated[str, vocabulary_option("Grounding layer the grounded tier reads.")] = DEFAULT_VOCABULARY,
    all_statuses: Annotated[bool, typer.Option("--all-statuses", help="Also compare instructions still in status "
                                               "todo in a copy (by default only what both worked on).")] = False,
    top: Annotated[int, typer.Option(help="How many disagreements the report lists, most serious first (0: all).")] = 50,
    show: Annotated[int, typer.Option(help="How many of them to print.")] = 10,
    json_out: Annotated[bool, typer.Option("--json", help="Print the report as JSON instead of tables.")] = False,
    png: Annotated[Path | None, typer.Option(help="Also draw the pairwise matrices and per-type F1 to this PNG "
                                             "(needs the plot extra).")] = None,
) -> None:
    """Agreement between annotators over the instructions their copies share (matched by id): F1 of tasks,
    task-argument pairs, grounded tuples and modifiers (exact and relaxed), Krippendorff's alpha and Cohen's
    kappa over per-token labels, per-type tables, a pairwise matrix and the disagreements to look at first."""
    from ...agreement.agree import agreement_report
    from ...agreement.report import plot, render
    from ...text import comma_list

    report = agreement_report(corpora, comma_list(names), vocabulary, all_statuses=all_statuses, top=top)
    if png is not None:
        plot(report, png)
    if json_out:
        sys.stdout.write(json.dumps(report, indent=2, ensure_ascii=False) + "\n")
    else:
        render(report, msg.console, show=show)
    if not report["overall"]["compared"]:
        msg.warn("no instruction was compared: the copies share no instruction that both worked on"
                 + ("" if all_statuses else " (--all-statuses compares those still todo too)"))
    if png is not None:
        msg.info(f"plot: {png}")

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from .. import msg
from ..app import app
from ..options import output_option


@app.command()
def assign(
    queue: Annotated[Path, typer.Argument(help="The annotation queue: a canonical corpus folder or .jsonl file.")],
    annotators: Annotated[list[str], typer.Option(help="Annotator names, comma-separated or repeated: ana,ben,chi.")],
    output: Annotated[Path, output_option("Folder for the queues, one corpus per annotator (replaced atomically).")],
    overlap: Annotated[float, typer.Option(help="Share of the (new) instructions given to several annotators.")] = 0.2,
    overlap_mode: Annotated[str, typer.Option(help="all: every annotator gets every shared instruction; pairs: two "
                                              "annotators each, every pair in turn.")] = "all",
    seed: Annotated[int, typer.Option(help="Seed of the choice: the same queue, names and seed give the same queues.")] = 0,
    keep: Annotated[Path | None, typer.Option(help="An earlier assignment folder to extend: what it gave stays, with "
                                              "the work in its queues; may be the output folder itself.")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
) -> None:
    """One annotation queue per annotator, with a seeded share of the instructions given to several of them so
    that agreement can be measured (`tage agree`)."""
    from ...agreement.assign import assign_queue
    from ...text import comma_list

    summary = assign_queue(queue, comma_list(annotators), output, overlap=overlap, seed=seed, mode=overlap_mode,
                           keep=keep)
    if json_out:
        sys.stdout.write(json.dumps(summary, indent=2) + "\n")
    for a in summary["annotators"]:
        msg.info(f"{a['name']}: {a['instructions']} instructions ({a['shared']} shared, {a['new']} new)")
        if not a["instructions"]:
            msg.warn(f"{a['name']} got nothing: every instruction was already assigned (add instructions to the queue)")
    if summary["missing_from_queue"]:
        msg.warn(f"{summary['missing_from_queue']} assigned instructions are no longer in the queue; their queues keep them")
    msg.good(f"assigned {summary['instructions']} instructions ({summary['shared']} shared) to "
             f"{len(summary['annotators'])} annotators in {output}")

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
def merge(
    corpora: Annotated[list[Path], typer.Argument(help="Two or more annotators' copies of one queue (folders or .jsonl).")],
    output: Annotated[Path, output_option("Corpus folder to write (replaced atomically), with merge.json.")],
    strategy: Annotated[str, typer.Option(help="agreed: what all copies have; majority: what most have; "
                                          "prefer=NAME: NAME's copy.")] = "agreed",
    names: Annotated[str | None, typer.Option(help="The corpora's names, comma-separated (default: the annotator "
                                              "each queue was assigned to, else the folder name).")] = None,
    name: Annotated[str | None, typer.Option(help="Name in the output manifest (default: the folder's).")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
) -> None:
    """Merge annotators' copies: what they agree on is taken; every instruction with a disagreement becomes
    needs_review with each copy kept as an alternative (provenance.extra.merge) for adjudication."""
    from ...agreement.merge import merge_corpora
    from ...text import comma_list

    s = merge_corpora(corpora, output, strategy, comma_list(names), name)
    if json_out:
        sys.stdout.write(json.dumps(s.as_dict(), indent=2) + "\n")
    msg.good(f"merged {s.instructions} instructions from {', '.join(s.names)} into {output} (strategy {s.strategy}): "
             f"{s.agreed} agreed, {s.needs_review} to review, {s.single} from one annotator, {s.unannotated} not worked on")
    if s.fallback:
        msg.warn(f"{s.fallback} disagreements had nothing agreed: their proposal is the first copy with tasks")
    if s.text_differs:
        msg.warn(f"{s.text_differs} instructions have different texts in different copies")

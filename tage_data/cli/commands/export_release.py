from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .. import msg
from ..app import export_app


@export_app.command("tage-release")
def export_tage_release(
    corpus: Annotated[Path, typer.Argument(help="A canonical corpus folder or .jsonl file.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Folder for <split>.csv files.")],
    vocabulary: Annotated[str, typer.Option(help="Grounding layer for the seq2seq column's labels.")] = "tage-release@1",
) -> None:
    """Write the release CSV format (input, tage_output, seq2seq_output). Modifiers survive in tage_output;
    grounding layers other than --vocabulary are dropped."""
    from ...corpus import iter_instructions
    from ...release import export_release

    counts = export_release(iter_instructions(corpus), output, vocabulary)
    msg.good(f"wrote {', '.join(f'{s}.csv ({n} rows)' for s, n in counts.items())} to {output}")

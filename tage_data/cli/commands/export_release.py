from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..app import export_app
from ..options import DEFAULT_VOCABULARY, allow_empty_option, output_option, vocabulary_option
from ._export_report import report_export


@export_app.command("tage-release")
def export_tage_release(
    corpus: Annotated[Path, typer.Argument(help="A canonical corpus folder or .jsonl file.")],
    output: Annotated[Path, output_option("Folder for <split>.csv files and export.json (replaced atomically).")],
    vocabulary: Annotated[str, vocabulary_option("Grounding layer for the seq2seq column's labels.")] = DEFAULT_VOCABULARY,
    allow_empty: Annotated[bool, allow_empty_option()] = False,
) -> None:
    """Write the release CSV format (input, tage_output, seq2seq_output). Modifiers survive in tage_output;
    grounding layers other than --vocabulary are dropped. Instructions a row cannot hold (a phrase with ',', ';'
    or ':', a span past the last token) are skipped and listed."""
    from ...corpus import iter_instructions
    from ...exports.release import SUFFIX, export_release

    report_export(export_release(iter_instructions(corpus), output, vocabulary, inputs=[corpus],
                                 allow_empty=allow_empty), output, SUFFIX)

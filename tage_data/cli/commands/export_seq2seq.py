from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from ...exports.seq2seq import DROPS, FORMATS
from ...inventory import DEFAULT_VOCABULARY
from ..app import export_app
from ..options import allow_empty_option, output_option, vocabulary_option
from ._export_report import report_export


#: the file formats of the library (typer checks the choice and lists it in --help)
FileFormat = Enum("FileFormat", {f: f for f in FORMATS}, type=str)

HELP = ("Source/target pairs for BART/T5 fine-tuning: the tokens, and the tagE seq2seq string "
        "(\"placing : put , theme : book :book ; ...\"), one <split>.jsonl or <split>.tsv per split.")


@export_app.command("seq2seq", help=f"{HELP}\n\n[bold]Drops:[/] {DROPS}")
def export_seq2seq(
    corpus: Annotated[Path, typer.Argument(help="A canonical corpus folder or .jsonl file.")],
    output: Annotated[Path, output_option("Folder for <split>.jsonl or <split>.tsv files (replaced atomically).")],
    vocabulary: Annotated[str, vocabulary_option("Grounding layer for the argument labels in the target.")] = DEFAULT_VOCABULARY,
    format: Annotated[FileFormat, typer.Option("--format", "-f", help="jsonl ({id, source, target} per line) or tsv.")]
    = FileFormat.jsonl,
    allow_empty: Annotated[bool, allow_empty_option()] = False,
) -> None:
    """Write seq2seq pairs; the help text is built from the library's DROPS so the two cannot disagree."""
    from ...corpus import iter_instructions
    from ...exports.seq2seq import export_seq2seq as run

    report_export(run(iter_instructions(corpus), output, vocabulary=vocabulary, fmt=format.value, inputs=[corpus],
                      allow_empty=allow_empty), output, f".{format.value}")

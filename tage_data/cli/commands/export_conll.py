from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ...exports.conll import DROPS
from ...inventory import DEFAULT_VOCABULARY
from ..app import export_app
from ..options import allow_empty_option, output_option, vocabulary_option
from ._export_report import report_export


HELP = ("CoNLL-style BIO for one grounding layer: a 'token<TAB>tag' line per token, '# id = ' and '# text = ' "
        "comments above each instruction, a blank line between instructions; one <split>.conll per split.")


@export_app.command("conll", help=f"{HELP}\n\n[bold]Drops:[/] {DROPS}")
def export_conll(
    corpus: Annotated[Path, typer.Argument(help="A canonical corpus folder or .jsonl file.")],
    output: Annotated[Path, output_option("Folder for <split>.conll files (replaced atomically).")],
    vocabulary: Annotated[str, vocabulary_option("The grounding layer to write (name@version or name).")] = DEFAULT_VOCABULARY,
    allow_empty: Annotated[bool, allow_empty_option()] = False,
) -> None:
    """Write CoNLL files; the help text is built from the library's DROPS so the two cannot disagree."""
    from ...corpus import iter_instructions
    from ...exports.conll import export_conll as run

    report_export(run(iter_instructions(corpus), output, vocabulary=vocabulary, inputs=[corpus], allow_empty=allow_empty),
                  output, ".conll")

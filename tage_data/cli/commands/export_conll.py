from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..app import export_app
from ._export_report import report_export


@export_app.command("conll")
def export_conll(
    corpus: Annotated[Path, typer.Argument(help="A canonical corpus folder or .jsonl file.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Folder for <split>.conll files (replaced atomically).")],
    vocabulary: Annotated[str, typer.Option(help="The grounding layer to write (name@version or name).")] = "tage-release@1",
) -> None:
    """CoNLL-style BIO: one 'token<TAB>tag' line per token of one grounding layer, '# id = ' and '# text = '
    comments above each instruction, a blank line between instructions.

    DROPS: the task layer (tasks, arguments, modifiers); every other grounding layer; the text where it
    differs from the tokens; status, provenance, annotator, timestamps, notes. Skips (and lists) instructions
    without the layer.
    """
    from ...corpus import iter_instructions
    from ...exports.conll import export_conll as run

    report_export(run(iter_instructions(corpus), output, vocabulary=vocabulary), output, ".conll")

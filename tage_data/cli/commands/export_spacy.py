from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ...extras import require
from ..app import export_app
from ..options import DEFAULT_VOCABULARY, allow_empty_option, output_option, vocabulary_option
from ._export_report import report_export


HELP = ("spaCy DocBin files, one <split>.spacy per split: the --vocabulary grounding layer as doc.ents; tasks, "
        "arguments and modifiers as span groups (\"tasks\", \"arguments\", \"modifiers\", linked by span-group "
        "attrs); other grounding layers as \"grounding:<name@version>\" span groups; everything else in "
        "doc.user_data[\"tage\"]. `tage import spacy` reads it back to the same instructions.\n\n"
        "Drops nothing. Skips (and lists) instructions a Doc cannot hold: a span past the last token, or a "
        "grounding layer of the wrong length. Needs the `nlp` extra (spaCy).")


@export_app.command("spacy", help=HELP)
def export_spacy(
    corpus: Annotated[Path, typer.Argument(help="A canonical corpus folder or .jsonl file.")],
    output: Annotated[Path, output_option("Folder for <split>.spacy DocBin files (replaced atomically).")],
    vocabulary: Annotated[str, vocabulary_option("The grounding layer that becomes doc.ents.")] = DEFAULT_VOCABULARY,
    allow_empty: Annotated[bool, allow_empty_option()] = False,
) -> None:
    """Write DocBin files (see HELP)."""
    require("nlp", "tage export spacy")  # before reading the corpus
    from ...corpus import iter_instructions
    from ...exports.docbin import export_docbin

    report_export(export_docbin(iter_instructions(corpus), output, vocabulary=vocabulary, inputs=[corpus],
                                allow_empty=allow_empty), output, ".spacy")

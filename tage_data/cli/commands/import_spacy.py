from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ...extras import require
from .. import msg
from ..app import import_app
from ..options import allow_empty_option, output_option


@import_app.command("spacy")
def import_spacy(
    path: Annotated[Path, typer.Argument(help="A folder written by `tage export spacy`, or one of its .spacy files.")],
    output: Annotated[Path, output_option("Corpus folder to write (replaced atomically).")],
    name: Annotated[str, typer.Option(help="Corpus name for the manifest.")] = "spacy-import",
    allow_empty: Annotated[bool, allow_empty_option()] = False,
) -> None:
    """Read spaCy DocBin files written by `tage export spacy` back into a canonical corpus (lossless).
    Needs the `nlp` extra."""
    require("nlp", "tage import spacy")
    from ...converters.base import import_corpus
    from ...converters.docbin import DocBinConverter

    r = import_corpus(DocBinConverter(path, name=name), output, allow_empty=allow_empty)
    msg.good(f"wrote {r.total} instructions to {output}")

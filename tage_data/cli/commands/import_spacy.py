from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .. import msg
from ..app import import_app


@import_app.command("spacy")
def import_spacy(
    path: Annotated[Path, typer.Argument(help="A folder written by `tage export spacy`, or one of its .spacy files.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Corpus folder to write (replaced atomically).")],
    name: Annotated[str, typer.Option(help="Corpus name for the manifest.")] = "spacy-import",
) -> None:
    """Read spaCy DocBin files written by `tage export spacy` back into a canonical corpus (lossless)."""
    from ...corpus import write_corpus
    from ...exports.docbin import read_docbin

    m = write_corpus(output, read_docbin(path), name=name)
    msg.good(f"wrote {sum(f.instructions for f in m.files)} instructions to {output}")

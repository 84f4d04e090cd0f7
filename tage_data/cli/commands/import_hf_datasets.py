from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .. import msg
from ..app import import_app


@import_app.command("hf-datasets")
def import_hf_datasets(
    path: Annotated[Path, typer.Argument(help="A folder written by `tage export hf-datasets`.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Corpus folder to write (replaced atomically).")],
    name: Annotated[str, typer.Option(help="Corpus name for the manifest.")] = "hf-datasets-import",
) -> None:
    """Read a DatasetDict written by `tage export hf-datasets` back into a canonical corpus (lossless).
    Needs the optional `datasets` package."""
    from ...corpus import write_corpus
    from ...exports.hf_datasets import load_hf_datasets, require_datasets

    require_datasets()
    m = write_corpus(output, load_hf_datasets(path), name=name)
    msg.good(f"wrote {sum(f.instructions for f in m.files)} instructions to {output}")

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ...extras import require
from .. import msg
from ..app import import_app
from ..options import allow_empty_option, output_option


@import_app.command("hf-datasets")
def import_hf_datasets(
    path: Annotated[Path, typer.Argument(help="A folder written by `tage export hf-datasets`.")],
    output: Annotated[Path, output_option("Corpus folder to write (replaced atomically).")],
    name: Annotated[str, typer.Option(help="Corpus name for the manifest.")] = "hf-datasets-import",
    allow_empty: Annotated[bool, allow_empty_option()] = False,
) -> None:
    """Read a DatasetDict written by `tage export hf-datasets` back into a canonical corpus (lossless).
    Needs the `hf` extra (Hugging Face datasets)."""
    require("hf", "tage import hf-datasets")
    from ...converters.base import import_corpus
    from ...converters.hf_datasets import DatasetDictConverter

    r = import_corpus(DatasetDictConverter(path, name=name), output, allow_empty=allow_empty)
    msg.good(f"wrote {r.total} instructions to {output}")

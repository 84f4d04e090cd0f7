from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .. import msg
from ..app import import_app
from ..options import allow_empty_option, output_option


@import_app.command("hf-hub")
def import_hf_hub(
    path: Annotated[Path, typer.Argument(help="A folder written by `tage export hf-hub` (or downloaded from a hub).")],
    output: Annotated[Path, output_option("Corpus folder to write (replaced atomically).")],
    name: Annotated[str | None, typer.Option(help="Corpus name for the manifest (default: the exported one).")] = None,
    allow_empty: Annotated[bool, allow_empty_option()] = False,
) -> None:
    """Read a dataset-hub folder written by `tage export hf-hub` back into a canonical corpus (lossless: the
    instructions and the manifest's name, version, description, license, citation and homepage). Needs the
    `hub` extra (pyarrow)."""
    from ...corpus import write_corpus
    from ...exports.hf_hub import hub_corpus_fields, read_hf_hub, require_hub

    require_hub("tage import hf-hub")
    fields = hub_corpus_fields(path)
    fields["name"] = name or fields.get("name") or path.name
    m = write_corpus(output, read_hf_hub(path), inputs=[path], allow_empty=allow_empty, **fields)
    msg.good(f"wrote {sum(f.instructions for f in m.files)} instructions to {output}")

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ...extras import require
from ..app import export_app
from ..options import allow_empty_option, output_option
from ._export_report import report_export


HELP = ("A Hugging Face DatasetDict saved to disk, one Dataset per corpus split (load it with "
        "datasets.load_from_disk(\"OUTPUT/dataset\")).\n\n"
        "Drops nothing: tokens, tasks, arguments, modifiers, every grounding layer, status, provenance (as JSON), "
        "annotator, timestamps and notes are all kept; `tage import hf-datasets` reads it back. Needs the `hf` extra "
        "(pip install 'tage[hf]').")


@export_app.command("hf-datasets", help=HELP)
def export_hf_datasets(
    corpus: Annotated[Path, typer.Argument(help="A canonical corpus folder or .jsonl file.")],
    output: Annotated[Path, output_option("Folder for the saved DatasetDict (replaced atomically).")],
    allow_empty: Annotated[bool, allow_empty_option()] = False,
) -> None:
    """Save a DatasetDict (see HELP)."""
    require("hf", "tage export hf-datasets")  # before reading the corpus
    from ...corpus import iter_instructions
    from ...exports.hf_datasets import export_hf_datasets as run

    report_export(run(iter_instructions(corpus), output, inputs=[corpus], allow_empty=allow_empty), output, "")

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..app import export_app
from ._export_report import report_export


HELP = ("A Hugging Face DatasetDict saved to disk, one Dataset per corpus split (load it with "
        "datasets.load_from_disk(\"OUTPUT/dataset\")).\n\n"
        "Drops nothing: tokens, tasks, arguments, modifiers, every grounding layer, status, provenance (as JSON), "
        "annotator, timestamps and notes are all kept; `tage import hf-datasets` reads it back. Needs the optional "
        "`datasets` package (pip install datasets).")


@export_app.command("hf-datasets", help=HELP)
def export_hf_datasets(
    corpus: Annotated[Path, typer.Argument(help="A canonical corpus folder or .jsonl file.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Folder for the saved DatasetDict (replaced atomically).")],
) -> None:
    """Save a DatasetDict (see HELP)."""
    from ...corpus import iter_instructions
    from ...exports.hf_datasets import export_hf_datasets as run
    from ...exports.hf_datasets import require_datasets

    require_datasets()  # fail before reading the corpus
    report_export(run(iter_instructions(corpus), output), output, "")

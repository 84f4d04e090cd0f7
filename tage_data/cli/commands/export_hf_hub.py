from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..app import export_app
from ..options import output_option
from ._export_report import report_export

HELP = ("A folder ready to push to a dataset hub: data/<split>.parquet, a dataset card (README.md with the YAML "
        "header the Hugging Face Hub reads and a short datasheet: source, annotation, the validator's known "
        "issues) and Croissant metadata (croissant.json, with each file's sha256). datasets.load_dataset(OUTPUT) "
        "gives back the splits; `tage import hf-hub` the canonical corpus.\n\n"
        "Drops nothing: the columns are those of `tage export hf-datasets`. License, citation, description and "
        "homepage come from the corpus manifest. Needs the `hub` and `hf` extras (pyarrow, datasets).")


@export_app.command("hf-hub", help=HELP)
def export_hf_hub(
    corpus: Annotated[Path, typer.Argument(help="A canonical corpus folder or .jsonl file.")],
    output: Annotated[Path, output_option("Folder to write for the hub (replaced atomically).")],
    pretty_name: Annotated[str | None, typer.Option(help="The card's pretty_name (default: the corpus name).")] = None,
) -> None:
    """Write a dataset-hub folder (see HELP)."""
    from ...exports.hf_hub import export_hf_hub as run

    report_export(run(corpus, output, pretty_name=pretty_name), output, ".parquet")

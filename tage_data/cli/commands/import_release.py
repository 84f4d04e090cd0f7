from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .. import msg
from ..app import import_app
from ..options import allow_empty_option, output_option


@import_app.command("tage-release")
def import_tage_release(
    folder: Annotated[Path, typer.Argument(help="The release folder (holding data/train.csv, dev.csv, test.csv).")],
    output: Annotated[Path, output_option("Corpus folder to write (replaced atomically).")],
    name: Annotated[str, typer.Option(help="Corpus name for the manifest, ids and provenance (for other "
                                      "corpora in the release's CSV format).")] = "tage-release",
    allow_empty: Annotated[bool, allow_empty_option()] = False,
    errata: Annotated[bool, typer.Option(help="Apply the reviewed corrections that ship with tagE for this corpus "
                                         "(corpora/recipes/errata/; each logged in repairs.jsonl).")] = False,
) -> None:
    """Import the tagE release CSVs: repairs only what is unambiguous, logs each repair in repairs.jsonl,
    and keeps rows that need a person with status needs_review."""
    from ...converters.base import import_corpus
    from ...converters.release import REPAIR_LOG, ReleaseConverter
    from ...errata import bundled_errata

    errata_file = bundled_errata(name) if errata else None
    if errata_file is not None and not errata_file.is_file():
        msg.fail(f"tagE ships no errata for {name!r}", fix="import without --errata")
    r = import_corpus(ReleaseConverter(folder, name=name, errata=errata_file), output, allow_empty=allow_empty)
    splits = ", ".join(f"{s} {n}" for s, n in r.by_split.items())
    msg.good(f"imported {r.rows} instructions ({splits}) into {output}")
    msg.info(f"{r.repairs} repairs in {r.repaired_rows} rows; log: {output / REPAIR_LOG}")
    if errata_file is not None:
        msg.info(f"{r.corrected} rows corrected by the errata ({errata_file.name}); logged with action 'corrected'")
    if r.needs_review:
        msg.warn(f"{len(r.needs_review)} rows kept with status needs_review: {', '.join(r.needs_review[:10])}"
                 + (" …" if len(r.needs_review) > 10 else ""))

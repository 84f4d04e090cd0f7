from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ...extras import require
from .. import msg
from ..app import import_app
from ..options import allow_empty_option, output_option, split_names


@import_app.command("alfred")
def import_alfred(
    path: Annotated[Path, typer.Argument(help="A traj_data.json, a split folder, the json_2.1.0 folder, or annotations.jsonl.")],
    output: Annotated[Path, output_option("Corpus folder to write (replaced atomically).")],
    split: Annotated[list[str] | None, typer.Option(help="Only these ALFRED splits (repeat or comma-separate), e.g. valid_seen.")] = None,
    task_type: Annotated[list[str] | None, typer.Option(help="Only these task types, e.g. pick_and_place_simple; 'none' = the test splits' trials.")] = None,
    field: Annotated[list[str] | None, typer.Option(help="task_desc and/or high_descs (default both).")] = None,
    sample: Annotated[int | None, typer.Option(help="Keep this many distinct sentences, balanced across task types.")] = None,
    seed: Annotated[int, typer.Option(help="Seed of the sample: the same seed gives the same queue.")] = 0,
    normalise: Annotated[str, typer.Option(help="What counts as the same sentence: none (byte-identical), space "
                                                 "(trim and collapse whitespace), punct (also drop trailing . ! ? , ; :) "
                                                 "or identity (what `tage validate` calls the same input: case and "
                                                 "punctuation aside).")] = "space",
    fold: Annotated[bool, typer.Option(help="Fold identical sentences of a split into one instruction with a count.")] = True,
    allow_empty: Annotated[bool, allow_empty_option()] = False,
) -> None:
    """Turn ALFRED's crowd sentences (every task_desc and high_descs entry) into unannotated instructions
    (status todo), tokenized with spaCy's English tokenizer; the raw sentence and where it came from are kept
    in provenance. See docs/alfred.md."""
    require("nlp", "tage import alfred")
    from ...converters.alfred import FIELDS, AlfredConverter, Selection
    from ...converters.base import import_corpus

    selection = Selection(splits=split_names(split), task_types=split_names(task_type),
                          fields=split_names(field) or frozenset(FIELDS), sample=sample, seed=seed)
    r = import_corpus(AlfredConverter(path, selection, mode=normalise, fold=fold), output, allow_empty=allow_empty)
    msg.good(f"wrote {r.written} instructions to {output} "
             f"({', '.join(f'{s} {n}' for s, n in sorted(r.by_split.items()))})")
    msg.info(f"read {r.trials} trials, {r.annotations} annotations, {r.sentences} sentences; "
             f"{r.selected_by_filter} passed the filters, {r.folded} folded as duplicates, {r.empty} empty")
    if sample is not None:
        msg.info("per task type: " + ", ".join(f"{t} {n}" for t, n in sorted(r.by_task_type.items())))
        if r.written < sample:
            msg.warn(f"asked for {sample} sentences but only {r.written} distinct ones match the selection")

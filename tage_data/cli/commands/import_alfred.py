from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .. import msg
from ..app import import_app


def _names(values: list[str] | None) -> frozenset[str]:
    """Repeated options and comma-separated lists both work: --split train,valid_seen --split tests_seen."""
    return frozenset(v.strip() for value in values or () for v in value.split(",") if v.strip())


@import_app.command("alfred")
def import_alfred(
    path: Annotated[Path, typer.Argument(help="A traj_data.json, a split folder, the json_2.1.0 folder, or annotations.jsonl.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Corpus folder to write (replaced atomically).")],
    split: Annotated[list[str] | None, typer.Option(help="Only these ALFRED splits (repeat or comma-separate), e.g. valid_seen.")] = None,
    task_type: Annotated[list[str] | None, typer.Option(help="Only these task types, e.g. pick_and_place_simple; 'none' = the test splits' trials.")] = None,
    field: Annotated[list[str] | None, typer.Option(help="task_desc and/or high_descs (default both).")] = None,
    sample: Annotated[int | None, typer.Option(help="Keep this many distinct sentences, balanced across task types.")] = None,
    seed: Annotated[int, typer.Option(help="Seed of the sample: the same seed gives the same queue.")] = 0,
    normalise: Annotated[str, typer.Option(help="What counts as the same sentence: none (byte-identical), space "
                                                 "(trim and collapse whitespace) or punct (also drop trailing . ! ? , ; :).")] = "space",
    fold: Annotated[bool, typer.Option(help="Fold identical sentences of a split into one instruction with a count.")] = True,
) -> None:
    """Turn ALFRED's crowd sentences (every task_desc and high_descs entry) into unannotated instructions
    (status todo), tokenized with spaCy's English tokenizer; the raw sentence and where it came from are kept
    in provenance. See docs/alfred.md."""
    from ...converters.alfred import FIELDS, Selection
    from ...converters.alfred import import_alfred as run

    selection = Selection(splits=_names(split), task_types=_names(task_type),
                          fields=_names(field) or frozenset(FIELDS), sample=sample, seed=seed)
    r = run(path, output, selection, mode=normalise, fold=fold)
    msg.good(f"wrote {r.written} instructions to {output} "
             f"({', '.join(f'{s} {n}' for s, n in sorted(r.by_split.items()))})")
    msg.info(f"read {r.trials} trials, {r.annotations} annotations, {r.sentences} sentences; "
             f"{r.selected_by_filter} passed the filters, {r.folded} folded as duplicates, {r.empty} empty")
    if sample is not None:
        msg.info("per task type: " + ", ".join(f"{t} {n}" for t, n in sorted(r.by_task_type.items())))
        if r.written < sample:
            msg.warn(f"asked for {sample} sentences but only {r.written} distinct ones match the selection")

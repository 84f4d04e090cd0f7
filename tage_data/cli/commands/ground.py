from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .. import msg
from ..app import app
from ..options import allow_empty_option, output_option, vocabulary_option


@app.command()
def ground(
    corpus: Annotated[Path, typer.Argument(help="A canonical corpus folder or .jsonl file (only read).")],
    vocabulary: Annotated[str, vocabulary_option("The new detector vocabulary: name, name@version or a "
                                                 "vocabulary .json file with lexicon and maps_from.")],
    output: Annotated[Path, output_option("Corpus folder to write (replaced atomically), with "
                                          "grounding-report.jsonl.")],
    keep_existing: Annotated[bool, typer.Option("--keep-existing", help="Keep the labels an existing layer of "
                                                "this vocabulary already gives (e.g. an annotator's fixes).")] = False,
    show: Annotated[int, typer.Option(help="How many instructions needing review to list.")] = 10,
    allow_empty: Annotated[bool, allow_empty_option()] = False,
) -> None:
    """Build the grounding layer for a new detector vocabulary from each argument's old grounding (through
    maps_from) and its words (lemmatised, against the lexicon). The task layer and old layers are kept;
    instructions with an ungrounded or ambiguous argument are marked needs_review and listed in the report."""
    from ...regrounding import ground_corpus

    r = ground_corpus(corpus, vocabulary, output, keep_existing=keep_existing, allow_empty=allow_empty)
    pct = (100 * r.grounded / r.arguments) if r.arguments else 0.0
    msg.good(f"grounded {r.grounded} of {r.arguments} arguments ({pct:.1f} %) in {r.instructions} instructions "
             f"against {r.vocabulary} into {output}")
    how = ", ".join(f"{k} {v}" for k, v in sorted(r.how.items()))
    msg.info(f"by evidence: {how}")
    if r.old_grounded:
        msg.info(f"of the {r.old_grounded} arguments an old layer grounded, {r.old_grounded_kept} "
                 f"({100 * r.coverage_of_old:.1f} %) are grounded in the new layer")
    if r.lost_classes:
        msg.info("old classes with no counterpart: "
                 + ", ".join(f"{k} {v}" for k, v in r.lost_classes.most_common(12)))
    if r.needs_review:
        msg.warn(f"{r.needs_review} instructions marked needs_review (ungrounded or ambiguous arguments):")
        for outcome in r.reviews[:show]:
            what = "; ".join(dict.fromkeys(f"{a.phrase!r} {a.how}" + (f" ({'/'.join(a.candidates)})" if a.candidates else "")
                                           for a in outcome.problems))  # a span with two types: once
            msg.warn(f"  {outcome.id}: {what or '; '.join(outcome.conflicts)}")
    if not r.installed:
        msg.warn(f"{r.vocabulary} is not in schemas/vocabularies: `tage validate` will report the new layer "
                 "as an unknown vocabulary (TG405) until the file is copied there (or TAGE_SCHEMAS points at it)")
    msg.info(f"report: {output / 'grounding-report.jsonl'}")

from __future__ import annotations

import json
import sys
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from ...splitting.overlap import CEILING_MEASURES
from ...text import comma_list
from .. import msg
from ..app import app
from ..options import output_option

#: the overlap measures a ceiling can apply to (typer checks the choice and lists it in --help)
Measure = Enum("Measure", {m.replace("-", "_"): m for m in CEILING_MEASURES}, type=str)


@app.command()
def split(
    corpus: Annotated[Path, typer.Argument(help="Corpus folder or .jsonl file to split (its current splits are pooled).")],
    output: Annotated[Path, output_option("Corpus folder to write (replaced atomically).")],
    ratios: Annotated[str, typer.Option(help="Ratios (0.6,0.1,0.3), counts (1180,182,580) or named (train=0.6,dev=0.1,test=0.3).")] = "0.6,0.1,0.3",
    names: Annotated[str | None, typer.Option(help="Split names, comma-separated (default train,dev,test for three).")] = None,
    seed: Annotated[int, typer.Option(help="Seed: the same corpus, options and seed give a byte-identical output.")] = 0,
    stratify: Annotated[str, typer.Option(help="Label families to balance: tasks, arity, arguments, corpus.")] = "tasks,arity",
    max_overlap: Annotated[list[str] | None, typer.Option("--max-overlap", help="Ceiling on a split's overlap with the others, e.g. test=0.6 (repeatable).")] = None,
    measure: Annotated[Measure, typer.Option(help="Overlap measure the ceiling applies to.")] = Measure.nn_jaccard,
    keep: Annotated[Path | None, typer.Option(help="An existing split corpus: its instructions stay in their splits; only new ones are placed.")] = None,
    group_key: Annotated[str | None, typer.Option(help="provenance.extra keys naming a leakage group, comma-separated, tried in order.")] = None,
    text_groups: Annotated[bool, typer.Option(help="Keep instructions with the same text (case, punctuation and hyphens aside) in one split.")] = True,
    text_min_words: Annotated[int, typer.Option(help="Only identical texts of at least this many words tie their instructions (and groups) together.")] = 1,
    nn_exact_up_to: Annotated[int, typer.Option(help="Splits up to this many instructions get the exact nearest-neighbour Jaccard mean.")] = 5000,
    nn_sample: Annotated[int, typer.Option(help="Larger splits: mean over a seeded sample of this many (Hoeffding bound reported).")] = 1000,
    name: Annotated[str | None, typer.Option(help="Name in the output manifest (default: the input's).")] = None,
    json_out: Annotated[bool, typer.Option("--json", help="Print the report as JSON on stdout instead of tables.")] = False,
    plot: Annotated[Path | None, typer.Option(help="Also draw the per-type distributions to this PNG file.")] = None,
) -> None:
    """Split a corpus into stratified, leak-free splits, with a report of how well the targets were met.

    Exit 0 when every --max-overlap ceiling was met, 1 when one was missed (the corpus is still written), 2 on
    unusable input or options."""
    from ...splitting import GROUP_KEYS, SplitOptions, parse_ceilings, parse_split_spec, split_corpus

    if plot is not None:  # before any work: a missing extra must not cost a whole split
        from ...extras import require

        require("plot", "tage split --plot")
    if nn_sample < 1 or nn_exact_up_to < 0:
        msg.fail("--nn-sample must be at least 1 and --nn-exact-up-to at least 0",
                 fix="e.g. --nn-sample 1000 --nn-exact-up-to 5000")
    spec = parse_split_spec(ratios, names)
    options = SplitOptions(spec=spec, seed=seed, families=comma_list(stratify),
                           group_keys=comma_list(group_key) or GROUP_KEYS, text_links=text_groups,
                           text_min_words=text_min_words,
                           ceilings=parse_ceilings(max_overlap, spec.names), measure=measure.value, keep=keep, name=name,
                           nn_exact_limit=nn_exact_up_to, nn_sample=nn_sample)
    report = split_corpus(corpus, output, options)
    if plot is not None:
        from ...splitting.report import plot as draw

        draw(report, plot)
    if json_out:
        sys.stdout.write(json.dumps(report, indent=2, ensure_ascii=False) + "\n")
    else:
        from ...splitting.report import render

        render(report, msg.console)
    sizes = ", ".join(f"{s['split']} {s['instructions']}" for s in report["splits"])
    msg.good(f"wrote {report['instructions']} instructions ({sizes}) to {output}")
    kept = report["kept"]
    if kept["requested"]:
        msg.info(f"kept {kept['found']} instructions where they were"
                 + (f"; {kept['missing_from_corpus']} kept ids are no longer in the corpus" if kept["missing_from_corpus"] else ""))
    if report["leakage"]["straddling_kept_units"]:
        msg.warn(f"{report['leakage']['straddling_kept_units']} groups already straddled splits in the kept corpus; "
                 "they were left as they are")
    leak = report["leakage"]
    off = [s for s in report["splits"] if s["instructions"] != s["target"]]
    if off:
        msg.warn("sizes missed: " + ", ".join(f"{s['split']} {s['instructions']} for {s['target']}" for s in off)
                 + f"; the largest unit of instructions that must stay together holds {leak['largest_unit']} "
                 f"({100 * leak['largest_unit_share']:.1f} %)")
        msg.info("identical short texts can chain whole groups together: try --text-min-words 4, "
                 "or --no-text-groups (identical texts across splits are then counted in the report)")
    if leak["identical_texts_in_several_splits"]:
        msg.warn(f"{leak['identical_texts_in_several_splits']} identical texts occur in more than one split "
                 "(text links were shortened or switched off)")
    missed = [c for c in report["overlap"]["ceilings"] if not c["met"]]
    for c in missed:
        msg.error(f"could not bring {c['measure']} of {c['split']} to {c['ceiling']:g}: reached {c['after']:.3f}, "
                  f"missed by {c['missed_by']:.3f}")
    if plot is not None:
        msg.info(f"plot: {plot}")
    raise typer.Exit(1 if missed else 0)

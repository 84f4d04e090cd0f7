from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .. import msg
from ..app import import_app
from ..options import DEFAULT_VOCABULARY, allow_empty_option, output_option, vocabulary_option


@import_app.command("huric")
def import_huric(
    folder: Annotated[Path, typer.Argument(help="The HuRIC 2.1 folder (en/<subset>/*.hrc and it/*.hrc).")],
    output: Annotated[Path, output_option("Corpus folder to write (replaced atomically).")],
    spans: Annotated[str, typer.Option(help="Argument spans: 'tage' (head noun phrase, no determiner, spatial "
                                            "words as modifiers) or 'huric' (HuRIC's whole constituents).")] = "tage",
    keep_unmapped: Annotated[bool, typer.Option("--keep-unmapped", help="Keep frames and elements with no tagE "
                                                "counterpart under their HuRIC names (the validator then "
                                                "reports them as unknown types).")] = False,
    resolve_pronouns: Annotated[bool, typer.Option("--resolve-pronouns", help="Point pronoun arguments ('it', "
                                                   "'them') at their antecedent, as tagE annotates them.")] = False,
    vocabulary: Annotated[str, vocabulary_option("Detector vocabulary of the grounding layer; 'huric-types' "
                                                 "keeps the semantic-map types; 'none' writes no layer.")]
    = DEFAULT_VOCABULARY,
    type_map: Annotated[Path | None, typer.Option(help="Entity type -> detector class file (default: "
                                                  "schemas/mappings/huric-types-<vocabulary>.json).")] = None,
    mapping: Annotated[Path | None, typer.Option(help="Frame/element mapping file (default: "
                                                 "schemas/mappings/huric.json).")] = None,
    language: Annotated[list[str] | None, typer.Option("--language", "-l", help="Only this language (en, it); "
                                                       "repeat for several.")] = None,
    readme: Annotated[Path | None, typer.Option(help="HuRIC README to compare counts with (default: "
                                                "FOLDER/README.md).")] = None,
    allow_empty: Annotated[bool, allow_empty_option()] = False,
) -> None:
    """Convert HuRIC 2.1 into a tagE corpus. Broken or unsafe files are reported and skipped (exit 1);
    the rest converts. A report (huric-report.json) compares the result with HuRIC's README tables."""
    from ...converters.base import import_corpus
    from ...converters.huric import REPORT, SPAN_MODES, HuricConverter, HuricOptions

    if spans not in SPAN_MODES:
        msg.fail(f"unknown --spans {spans!r}", fix="use --spans tage or --spans huric")
    options = HuricOptions(spans=spans, keep_unmapped=keep_unmapped, resolve_pronouns=resolve_pronouns,
                           vocabulary=None if vocabulary == "none" else vocabulary, type_map=type_map,
                           mapping=mapping, languages=tuple(language or ()))
    r = import_corpus(HuricConverter(folder, options, readme), output, allow_empty=allow_empty)
    langs = ", ".join(f"{k} {v}" for k, v in sorted(r.examples.items()))
    msg.good(f"converted {r.converted} of {r.files} files ({langs}) into {output}")
    dropped = sum(r.frames_unmapped.values())
    if dropped:
        verb = "kept under HuRIC names" if keep_unmapped else "dropped"
        msg.info(f"{dropped} frames without a tagE counterpart {verb}: "
                 + ", ".join(f"{k} {v}" for k, v in r.frames_unmapped.most_common()))
    if r.elements_unmapped:
        verb = "kept under HuRIC names" if keep_unmapped else "dropped"
        msg.info(f"{sum(r.elements_unmapped.values())} frame elements {verb}: "
                 + ", ".join(f"{k} {v}" for k, v in r.elements_unmapped.most_common()))
    if r.nested:
        msg.info(f"{sum(r.nested.values())} arguments read inside another's element: "
                 + ", ".join(f"{k} {v}" for k, v in r.nested.most_common()))
    if r.relative:
        msg.info("relative clauses: " + ", ".join(f"{v} {k}" for k, v in r.relative.most_common()))
    if r.pronouns:
        msg.info("pronouns: " + ", ".join(f"{v} {k}" for k, v in r.pronouns.items()))
    if r.grounding:
        msg.info("grounding: " + ", ".join(f"{v} {k}" for k, v in sorted(r.grounding.items())))
    c = r.comparison
    if c is not None and c.readme_found:
        msg.info(f"README check: {c.agree} of {c.checked} counts agree")
        for d in c.disagreements:
            msg.warn(f"README disagrees: {d}")
    elif c is not None:
        msg.warn("no README.md found: counts not compared (pass --readme)")
    msg.info(f"report: {output / REPORT}")
    for p in r.problems:
        msg.error(str(p))
    if r.problems:
        msg.error(f"{len(r.problems)} files could not be converted; the other {r.converted} were")
        raise typer.Exit(1)

"""``tage split`` on files: read a corpus (and a kept split), split it, write the canonical corpus and a report.

The corpus is read twice (once for the features, once to write it), so it may change in between; that is found
while writing, before the swap, and the report goes into the same swap: a failure leaves the output as it was.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from ..corpus import CORPUS_OUTPUT, iter_records, load_manifest_or_none, write_corpus
from ..errors import InputError, TageError
from ..model import Instruction
from ..output_guard import check_output
from .core import split_features
from .features import DEFAULT_FAMILIES, GROUP_KEYS, LABEL_FAMILIES, FeatureBuilder
from .targets import SplitSpec

REPORT_FILE = "split-report.json"


@dataclass
class SplitOptions:
    spec: SplitSpec
    seed: int = 0
    families: tuple[str, ...] = DEFAULT_FAMILIES
    group_keys: tuple[str, ...] = GROUP_KEYS
    text_links: bool = True
    text_min_words: int = 1
    ceilings: dict[str, float] = field(default_factory=dict)
    measure: str = "nn-jaccard"
    keep: Path | None = None
    name: str | None = None
    nn_exact_limit: int = 5000  # splits up to this size get the exact nearest-neighbour mean
    nn_sample: int = 1000  # larger ones a seeded sample of this many instructions


def read_kept(path: Path, names: tuple[str, ...]) -> dict[str, str]:
    """id → split of every instruction of an existing split corpus."""
    kept: dict[str, str] = {}
    for rec in iter_records(path):
        ins = rec.instruction
        if ins.split is None:
            raise InputError(f"instruction {ins.id!r} in the --keep corpus has no split", file=str(rec.file),
                             line=rec.line, fix="--keep takes a corpus written by `tage split` (every instruction has a split)")
        if ins.split not in names:
            raise InputError(f"kept split {ins.split!r} is not one of the splits asked for ({', '.join(names)})",
                             file=str(rec.file), line=rec.line,
                             fix=f"name the splits as in the kept corpus, e.g. --names {','.join(sorted({ins.split, *names}))}")
        if ins.id in kept:
            raise InputError(f"instruction id {ins.id!r} occurs twice in the --keep corpus", file=str(rec.file),
                             line=rec.line, fix="ids must be unique; run `tage validate` on it")
        kept[ins.id] = ins.split
    return kept


def split_corpus(corpus: Path, out: Path, options: SplitOptions) -> dict:
    """Split ``corpus`` into ``out`` (written atomically, with split-report.json in the same swap); returns the
    report. ``options.keep`` may be ``out`` itself: it is read whole before anything is written."""
    corpus, out = Path(corpus), Path(out)
    check_output(out, CORPUS_OUTPUT, [corpus])  # before the work; the writer checks again before its swap
    names = options.spec.names
    for f in options.families:
        if f not in LABEL_FAMILIES:
            raise TageError(f"unknown stratification label family {f!r}",
                            fix=f"choose from {', '.join(LABEL_FAMILIES)}")
    kept_split = read_kept(options.keep, names) if options.keep else {}
    split_index = {n: j for j, n in enumerate(names)}

    builder = FeatureBuilder(options.families, options.group_keys, options.text_links, options.text_min_words)
    seen: set[str] = set()
    kept_found = 0
    for rec in iter_records(corpus):
        ins = rec.instruction
        if ins.id in seen:
            raise InputError(f"instruction id {ins.id!r} occurs twice", file=str(rec.file), line=rec.line,
                             fix="ids must be unique within a corpus; run `tage validate` to see every problem")
        seen.add(ins.id)
        k = kept_split.get(ins.id)
        kept_found += k is not None
        builder.add(ins, split_index[k] if k is not None else -1)
    features = builder.build()
    if not len(features):
        raise InputError("the corpus holds no instructions", file=str(corpus))
    del seen

    targets = options.spec.counts_for(len(features))
    result = split_features(features, names, targets, seed=options.seed, ceilings=options.ceilings,
                            measure=options.measure, nn_exact_limit=options.nn_exact_limit,
                            nn_sample=options.nn_sample)
    manifest = load_manifest_or_none(corpus)
    name = options.name or (manifest.name if manifest else corpus.stem)
    carried = {f: getattr(manifest, f) for f in ("description", "license", "citation", "homepage", "version")
               if manifest is not None and getattr(manifest, f)}
    report = {
        "corpus": str(corpus),
        "output": str(out),
        "spec": options.spec.describe(),
        "families": list(options.families),
        "group_keys": list(options.group_keys),
        "text_links": options.text_links,
        "text_min_words": options.text_min_words,
        "kept": {"path": str(options.keep) if options.keep else None, "requested": len(kept_split),
                 "found": kept_found, "missing_from_corpus": len(kept_split) - kept_found},
        **result.report,
    }
    write_corpus(out, _with_splits(corpus, result.assignment, names), name=name, inputs=[corpus],
                 extra_files=lambda: {REPORT_FILE: json.dumps(_portable(report), indent=2, ensure_ascii=False) + "\n"},
                 **carried)
    return report


def _portable(report: dict) -> dict:
    """The report as saved beside the corpus: no paths, so that the folder is byte-identical wherever it is made."""
    return {k: v for k, v in report.items() if k not in ("corpus", "output")} | {
        "kept": {k: v for k, v in report["kept"].items() if k != "path"}}


def _with_splits(corpus: Path, assignment: list[int], names: tuple[str, ...]) -> Iterator[Instruction]:
    """The corpus read again, each instruction in its split; raises (inside the writer, so before the swap) when
    the corpus now holds more or fewer instructions than when it was split."""
    it = iter(assignment)
    for rec in iter_records(corpus):
        j = next(it, None)
        if j is None:
            break
        ins = rec.instruction
        yield ins if ins.split == names[j] else ins.model_copy(update={"split": names[j]})
    else:
        if next(it, None) is None:
            return
    raise TageError(f"{corpus} changed while it was being split", fix="run the split again")

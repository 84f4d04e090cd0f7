"""Build the bundled household corpus from its release-format source.

    python corpora/household/build.py            # writes corpora/household/corpus/
    python corpora/household/build.py -o OUT     # writes OUT instead

The source (``source/{train,dev,test}.csv``, columns input, tage_output, seq2seq_output) is read with
the same analysis the release importer uses, so the two notations are cross-checked row by row and the
grounding layer is derived from the seq2seq column. Unlike the importer, this script repairs nothing:
the source is ours, so any error-level finding is a mistake to fix in the CSV, and the build stops with
the file, line and finding instead of writing a corpus.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))  # run from a checkout without installing

from tage_data.codecs.release_csv import CsvProblem, read_release_csv  # noqa: E402
from tage_data.corpus import Manifest, write_corpus  # noqa: E402
from tage_data.errors import InputError  # noqa: E402
from tage_data.inventory import DEFAULT_VOCABULARY, load_inventory, load_vocabulary  # noqa: E402
from tage_data.model import Instruction  # noqa: E402
from tage_data.converters.release import analyse_row, release_files  # noqa: E402
from tage_data.exports.release import instruction_to_row  # noqa: E402

NAME = "household"
# Findings that the source has on purpose: one verb governing two object sets ("put the knife and the fork
# in the drawer") is written, as in the tagE release, as two substructures that share the task span.
DELIBERATE = frozenset({"TG304"})
SOURCE = HERE / "source"
OUT = HERE / "corpus"
DESCRIPTION = ("Household robot instructions written for the tagE toolkit (not taken from any public corpus), "
               f"annotated with tasks, arguments, modifiers and a {DEFAULT_VOCABULARY} grounding layer. "
               "Small by design: the default data of the demo and the tests.")


def iter_household(source: Path = SOURCE) -> Iterator[Instruction]:
    """Every instruction of the source, in file order, with ids ``household/<split>/<nnnn>``.

    Raises :class:`InputError` at the first CSV problem, at any finding that is not deliberate (errors and
    warnings alike: the source is ours and should be clean), and at a row not written in the canonical
    notation (so that the source reads the same as an export of the built corpus).
    """
    inv, vocab = load_inventory(), load_vocabulary(DEFAULT_VOCABULARY)
    for split, path in release_files(source):
        problems: list[CsvProblem] = []
        for row in read_release_csv(path, problems):
            if problems:
                p = problems[0]
                raise InputError(p.message, file=str(p.file), line=p.line, fix=p.fix)
            analysis = analyse_row(row, split, inv, vocab, corpus=NAME)
            unexpected = [f for f in analysis.findings if f.code not in DELIBERATE]
            if unexpected:
                f = unexpected[0]
                raise InputError(f"{f.code} {f.severity}: {f.message}", file=str(path), line=row.line,
                                 fix=f.fix or "correct this row of the source CSV")
            canonical = instruction_to_row(analysis.instruction, DEFAULT_VOCABULARY)
            for column, given, wanted in zip(("input", "tage_output", "seq2seq_output"),
                                             (row.input, row.tage_output, row.seq2seq_output), canonical):
                if given != wanted:
                    raise InputError(f"{column} is not in the canonical notation", file=str(path), line=row.line,
                                     fix=f"write it as: {wanted}")
            yield analysis.instruction
        if problems:
            p = problems[0]
            raise InputError(p.message, file=str(p.file), line=p.line, fix=p.fix)


def build(out: Path = OUT, source: Path = SOURCE) -> Manifest:
    return write_corpus(out, iter_household(source), name=NAME, description=DESCRIPTION, license="MIT")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-o", "--out", type=Path, default=OUT, help="output corpus folder (default: %(default)s)")
    parser.add_argument("--source", type=Path, default=SOURCE, help="folder with train/dev/test.csv")
    args = parser.parse_args(argv)
    try:
        manifest = build(args.out, args.source)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    counts = ", ".join(f"{f.split} {f.instructions}" for f in manifest.files)
    print(f"wrote {args.out}: {counts}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The data model -> the tagE release CSVs (``<split>.csv``: input, tage_output, seq2seq_output).

:func:`instruction_to_row` is the in-memory core (one instruction, one row in the canonical notations);
:func:`export_release` writes the rows of each split to its file, all of them and an ``export.json`` note in one
folder swapped in whole, as every export is (:func:`common.export_folder`): it never replaces the CSVs of a
folder it did not write, and no CSV of an earlier export survives it. Modifiers survive in ``tage_output``; the
seq2seq column's groundings come from one layer, so the other layers are dropped. The other direction, with
its tolerant analysis, is :mod:`tage_data.converters.release`.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from ..codecs.release_csv import write_release_csv
from ..codecs.seq2seq import Seq2SeqArgument, Seq2SeqTask, write_seq2seq
from ..codecs.spanstring import write_span_string
from ..grounding import grounding_of
from ..inventory import DEFAULT_VOCABULARY
from ..model import Instruction
from ..splitfiles import group_by_split
from .common import ExportReport, check_replaceable, export_folder, span_outside, write_info

FORMAT = "tage-release"
SUFFIX = ".csv"
DROPS = ("grounding layers other than the chosen one, and the extent of its chunks in the seq2seq column (one "
         "label per argument, 'unk' where none); status, provenance, annotator, timestamps and notes. Instructions "
         "whose row cannot be written (a phrase holding ',', ';' or ':', a span past the last token) are skipped.")


def instruction_to_seq2seq(ins: Instruction, vocabulary: str = DEFAULT_VOCABULARY, unknown: str = "unk") -> tuple[Seq2SeqTask, ...]:
    """The seq2seq view of an instruction: lowercased types and phrases, groundings from the layer."""
    layer = ins.layer(vocabulary)
    toks = [t.lower() for t in ins.tokens]
    return tuple(
        Seq2SeqTask(t.type.lower(), " ".join(toks[t.span.start : t.span.end + 1]), tuple(
            Seq2SeqArgument(a.type.lower(), " ".join(toks[a.span.start : a.span.end + 1]), grounding_of(layer, a.span, unknown))
            for a in t.arguments))
        for t in ins.tasks
    )


def instruction_to_row(ins: Instruction, vocabulary: str = DEFAULT_VOCABULARY) -> tuple[str, str, str]:
    """(input, tage_output, seq2seq_output); ValueError when a column cannot be written (a phrase holding
    ',', ';' or ':' has no seq2seq form, a span past the last token no phrase)."""
    if (why := span_outside(ins)) is not None:
        raise ValueError(why)
    return " ".join(ins.tokens), write_span_string(ins.tasks), write_seq2seq(instruction_to_seq2seq(ins, vocabulary))


def export_release(instructions: Iterable[Instruction], out_dir: Path | str,
                   vocabulary: str = DEFAULT_VOCABULARY, *, inputs: Iterable[Path | str] = (),
                   allow_empty: bool = False) -> ExportReport:
    """Write ``<split>.csv`` per split (``instructions.csv`` if unsplit) and ``export.json``, in one swap; an
    instruction whose row cannot be written is skipped and listed in the report. ``inputs`` and ``allow_empty``
    go to the output guard."""
    check_replaceable(out_dir, FORMAT, inputs)  # before the rows are built
    report = ExportReport()
    rows = group_by_split(instructions, lambda ins: instruction_to_row(ins, vocabulary), report)
    with export_folder(out_dir, FORMAT, report, inputs=inputs, allow_empty=allow_empty) as tmp:
        for stem, split_rows in rows.items():
            write_release_csv(tmp / f"{stem}{SUFFIX}", split_rows)
        write_info(tmp, FORMAT, report, DROPS, vocabulary=vocabulary)
    return report

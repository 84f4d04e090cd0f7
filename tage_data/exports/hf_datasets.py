"""A Hugging Face ``datasets.DatasetDict`` saved to disk: one ``Dataset`` per split, every field kept.

Columns: ``id``, ``text``, ``tokens``, ``tasks`` (list of {start, end, type, arguments: list of {start, end,
type, modifiers: list of {start, end, type}}}), ``grounding`` (list of {vocabulary, tags}), ``split``,
``status``, ``provenance`` (the Provenance as a JSON string: its ``extra`` is a free dictionary that Arrow
cannot type), ``annotator``, ``updated_at`` (ISO 8601) and ``notes``. Spans are 0-based and inclusive, as in
the canonical format. :func:`load_hf_datasets` reads it back to the same instructions;
:func:`encode_dataset_dict` and :func:`decode_dataset_dict` are the in-memory cores both wrap.

The ``datasets`` package (the ``hf`` extra) is optional and imported only here, when used.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator
from datetime import datetime
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..extras import import_module
from ..model import Argument, GroundingLayer, Instruction, Modifier, Provenance, Span, Task
from ..splitfiles import group_by_split, split_stem
from .common import ExportReport, check_replaceable, export_folder, write_info

FORMAT = "hf-datasets"
DROPS = "nothing: every field of every instruction is kept"
_SPLIT_NAME = re.compile(r"\w+(\.\w+)*")


def require_datasets(what: str = "a Hugging Face DatasetDict"):
    """The ``datasets`` module (the ``hf`` extra), or :class:`~tage_data.extras.MissingExtraError`."""
    datasets = import_module("datasets", "hf", what)
    if hasattr(datasets, "disable_progress_bars"):
        datasets.disable_progress_bars()
    return datasets


def arrow_schema():
    """The columns as a pyarrow schema, for writers that need pyarrow only (``tage export hf-hub``: the ``hub``
    extra). It is :func:`features` in Arrow's types; tests/test_hf_hub.py checks that the two agree."""
    pa = import_module("pyarrow", "hub", "the Arrow column types")
    span = [("start", pa.int32()), ("end", pa.int32()), ("type", pa.string())]
    argument = pa.struct([*span, ("modifiers", pa.list_(pa.struct(span)))])
    task = pa.struct([*span, ("arguments", pa.list_(argument))])
    string = pa.string()
    return pa.schema([
        ("id", string), ("text", string), ("tokens", pa.list_(string)), ("tasks", pa.list_(task)),
        ("grounding", pa.list_(pa.struct([("vocabulary", string), ("tags", pa.list_(string))]))),
        ("split", string), ("status", string), ("provenance", string), ("annotator", string),
        ("updated_at", string), ("notes", pa.list_(string)),
    ])


def features(datasets):
    """The columns as ``datasets.Features`` (the ``hf`` extra)."""
    Value = datasets.Value
    List = getattr(datasets, "List", None) or (lambda f: [f])  # datasets < 4 spells a list of structs [f]
    span = {"start": Value("int32"), "end": Value("int32"), "type": Value("string")}
    modifier = dict(span)
    argument = {**span, "modifiers": List(modifier)}
    task = {**span, "arguments": List(argument)}
    return datasets.Features({
        "id": Value("string"), "text": Value("string"), "tokens": List(Value("string")),
        "tasks": List(task), "grounding": List({"vocabulary": Value("string"), "tags": List(Value("string"))}),
        "split": Value("string"), "status": Value("string"), "provenance": Value("string"),
        "annotator": Value("string"), "updated_at": Value("string"), "notes": List(Value("string")),
    })


def _span(x) -> dict:
    return {"start": x.span.start, "end": x.span.end, "type": x.type}


def row_of(ins: Instruction) -> dict[str, Any]:
    return {
        "id": ins.id, "text": ins.text, "tokens": list(ins.tokens),
        "tasks": [{**_span(t), "arguments": [{**_span(a), "modifiers": [_span(m) for m in a.modifiers]}
                                             for a in t.arguments]} for t in ins.tasks],
        "grounding": [{"vocabulary": g.vocabulary, "tags": list(g.tags)} for g in ins.grounding],
        "split": ins.split, "status": ins.status.value,
        "provenance": ins.provenance.model_dump_json() if ins.provenance is not None else None,
        "annotator": ins.annotator, "updated_at": ins.updated_at.isoformat() if ins.updated_at else None,
        "notes": list(ins.notes),
    }


def instruction_of(row: dict[str, Any]) -> Instruction:
    def span(d) -> Span:
        return Span(start=d["start"], end=d["end"])

    return Instruction(
        id=row["id"], text=row["text"], tokens=tuple(row["tokens"]),
        tasks=tuple(Task(span=span(t), type=t["type"], arguments=tuple(
            Argument(span=span(a), type=a["type"], modifiers=tuple(Modifier(span=span(m), type=m["type"])
                                                                     for m in a["modifiers"]))
            for a in t["arguments"])) for t in row["tasks"]),
        grounding=tuple(GroundingLayer(vocabulary=g["vocabulary"], tags=tuple(g["tags"])) for g in row["grounding"]),
        split=row["split"], status=row["status"],
        provenance=Provenance.model_validate_json(row["provenance"]) if row["provenance"] is not None else None,
        annotator=row["annotator"],
        updated_at=datetime.fromisoformat(row["updated_at"]) if row["updated_at"] is not None else None,
        notes=tuple(row["notes"]),
    )


def dataset_split_name(split: str | None) -> str:
    """The DatasetDict key: the split itself where ``datasets`` accepts it (``\\w+(\\.\\w+)*``)."""
    key = split_stem(split)
    if not _SPLIT_NAME.fullmatch(key):
        raise InputError(f"split {key!r} is not a name a DatasetDict accepts",
                         fix="use letters, digits, '_' and '.' in split names")
    return key


def encode_dataset_dict(instructions: Iterable[Instruction], report: ExportReport):
    """The in-memory core of :func:`export_hf_datasets`: a ``DatasetDict``, one ``Dataset`` per split."""
    datasets = require_datasets()
    rows = group_by_split(instructions, row_of, report, key=dataset_split_name)
    feats = features(datasets)
    return datasets.DatasetDict({
        name: datasets.Dataset.from_dict({col: [r[col] for r in split_rows] for col in feats}, features=feats)
        for name, split_rows in rows.items()})


def decode_dataset_dict(dd, where: str) -> Iterator[Instruction]:
    """The in-memory core of :func:`load_hf_datasets`: the instructions of a ``DatasetDict`` (or one
    ``Dataset``) with these columns, split by split."""
    datasets = require_datasets()
    parts = dd.values() if isinstance(dd, datasets.DatasetDict) else [dd]
    for ds in parts:
        missing = [c for c in ("id", "text", "tokens", "tasks", "grounding") if c not in ds.column_names]
        if missing:
            raise InputError(f"dataset lacks the columns {', '.join(missing)}", file=where)
        for i, row in enumerate(ds):
            try:
                yield instruction_of(row)
            except (KeyError, ValueError, TypeError) as e:
                raise InputError(f"row {i} is not a tagE instruction: {e}", file=where) from None


def export_hf_datasets(instructions: Iterable[Instruction], out: Path | str, *, inputs: Iterable[Path | str] = (),
                       allow_empty: bool = False) -> ExportReport:
    """Save a DatasetDict at ``out``. Rows of a split are held in memory until it is built. ``inputs`` and
    ``allow_empty`` go to the output guard."""
    datasets = require_datasets("tage export hf-datasets")
    check_replaceable(out, FORMAT, inputs)  # before the rows are built
    report = ExportReport()
    dd = encode_dataset_dict(instructions, report)
    with export_folder(out, FORMAT, report, inputs=inputs, allow_empty=allow_empty) as tmp:
        dd.save_to_disk(str(tmp / "dataset"))
        write_info(tmp, FORMAT, report, DROPS, datasets_version=datasets.__version__)
    return report


def load_hf_datasets(path: Path | str) -> Iterator[Instruction]:
    """The instructions of an export folder (or of any DatasetDict folder with these columns), split by split."""
    datasets = require_datasets("tage import hf-datasets")
    path = Path(path)
    target = path / "dataset" if (path / "dataset").is_dir() else path
    try:
        dd = datasets.load_from_disk(str(target))
    except FileNotFoundError as e:
        raise InputError(f"not a saved Hugging Face dataset: {e}", file=str(path),
                         fix="pass a folder written by `tage export hf-datasets`") from None
    yield from decode_dataset_dict(dd, str(target))

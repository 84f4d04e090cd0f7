"""A folder ready to push to a dataset hub (the Hugging Face Hub): Parquet per split, a dataset card, Croissant.

Layout of the output folder::

    README.md              dataset card: the YAML header the hub reads (license, pretty_name, task_categories,
                           size_categories, configs with data_files per split, citation) and a short datasheet
                           (source, how it was annotated, known issues from the validator)
    croissant.json         Croissant 1.0 JSON-LD: one FileObject per Parquet file with its sha256, one RecordSet
                           per split describing every column
    data/<split>.parquet   one row per instruction, in the column layout of the ``hf-datasets`` export
                           (:func:`hf_datasets.row_of`, typed by :func:`hf_datasets.arrow_schema`), so the two
                           exports can never drift apart
    export.json            the tage export note, with each file's sha256 and the corpus metadata, so that
                           :func:`read_hf_hub` (``tage import hf-hub``) gives back the corpus losslessly

Everything is built in a temp folder and swapped in once (:func:`common.export_folder`). The output holds no
time stamp: the same corpus gives the same bytes. ``pyarrow`` (the ``hub`` extra) is imported only here.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from pydantic import ValidationError

from .. import __version__
from ..corpus import Manifest, iter_instructions, load_manifest_or_none, sha256_file
from ..errors import InputError
from ..extras import import_module, require
from ..findings import CODES
from ..model import Instruction
from ..validator import ValidationSummary, validate_paths
from .common import INFO, ExportReport, check_replaceable, export_folder, read_info, write_info
from .hf_datasets import arrow_schema, dataset_split_name, instruction_of, row_of

FORMAT = "hf-hub"
DROPS = "nothing: every field of every instruction is kept (the hf-datasets column layout)"
CARD = "README.md"
CROISSANT = "croissant.json"
DATA = "data"
CORPUS_FIELDS = ("name", "version", "description", "license", "citation", "homepage")  # kept for the import
_BATCH = 8192  # rows per Parquet write: memory stays flat in corpus size

# The column documentation shown in the card and in the Croissant fields.
COLUMNS = {
    "id": "stable instruction id",
    "text": "the instruction as written",
    "tokens": "whitespace tokens of the text; every span counts these, 0-based and inclusive",
    "tasks": "the task layer: each task a span with a type and its arguments (span, type, modifiers)",
    "grounding": "grounding layers: one BIO tag per token against a named detector vocabulary",
    "split": "the corpus split (null when the corpus has none)",
    "status": "annotation status: todo, in_progress, done or needs_review",
    "provenance": "source corpus, original id/file/row and extras, as a JSON string",
    "annotator": "who annotated it last (null when unknown)",
    "updated_at": "when it was last annotated, ISO 8601 (null when unknown)",
    "notes": "free-text notes of the annotators",
}
_CROISSANT_CONTEXT = {  # the standard Croissant 1.0 @context
    "@language": "en", "@vocab": "https://schema.org/", "citeAs": "cr:citeAs", "column": "cr:column",
    "conformsTo": "dct:conformsTo", "cr": "http://mlcommons.org/croissant/",
    "rai": "http://mlcommons.org/croissant/RAI/",
    "data": {"@id": "cr:data", "@type": "@json"}, "dataType": {"@id": "cr:dataType", "@type": "@vocab"},
    "dct": "http://purl.org/dc/terms/", "equivalentProperty": "cr:equivalentProperty",
    "examples": {"@id": "cr:examples", "@type": "@json"}, "extract": "cr:extract", "field": "cr:field",
    "fileProperty": "cr:fileProperty", "fileObject": "cr:fileObject", "fileSet": "cr:fileSet", "format": "cr:format",
    "includes": "cr:includes", "isLiveDataset": "cr:isLiveDataset", "jsonPath": "cr:jsonPath", "key": "cr:key",
    "md5": "cr:md5", "parentField": "cr:parentField", "path": "cr:path", "recordSet": "cr:recordSet",
    "references": "cr:references", "regex": "cr:regex", "repeated": "cr:repeated", "replace": "cr:replace",
    "samplingRate": "cr:samplingRate", "sc": "https://schema.org/", "separator": "cr:separator", "source": "cr:source",
    "subField": "cr:subField", "transform": "cr:transform",
}
# The hub's size_categories, by upper bound.
_SIZES = [(1_000, "n<1K"), (10_000, "1K<n<10K"), (100_000, "10K<n<100K"), (1_000_000, "100K<n<1M"),
          (10_000_000, "1M<n<10M"), (100_000_000, "10M<n<100M")]


def require_hub(what: str = "tage export hf-hub"):
    """pyarrow and its Parquet module, or a clear message naming the ``hub`` extra."""
    require("hub", what)
    return import_module("pyarrow", "hub", what), import_module("pyarrow.parquet", "hub", what)


# --- what the datasheet says ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Issue:
    """The validator findings of one code."""

    code: str
    severity: str
    what: str
    count: int
    first: str  # the first instruction (or file) it was found in


def validator_issues(corpus: Path | str) -> tuple[list[Issue], ValidationSummary]:
    """Run the validator over the corpus and count its findings by code, in code order."""
    summary = ValidationSummary()
    first: dict[str, str] = {}
    for f in validate_paths([corpus], summary=summary):
        first.setdefault(f.code, f.id or f"{Path(f.file).name}:{f.line}")
    return [Issue(code, CODES[code][0], CODES[code][1], n, first[code])
            for code, n in sorted(summary.by_code.items())], summary


@dataclass
class Profile:
    """What the datasheet reports about the instructions, gathered as they stream past."""

    splits: Counter = field(default_factory=Counter)
    statuses: Counter = field(default_factory=Counter)
    sources: Counter = field(default_factory=Counter)  # provenance corpus
    layers: Counter = field(default_factory=Counter)  # grounding vocabulary -> instructions with such a layer
    annotators: set = field(default_factory=set)
    tasks: int = 0
    arguments: int = 0
    modifiers: int = 0

    def add(self, key: str, ins: Instruction) -> None:
        self.splits[key] += 1
        self.statuses[ins.status.value] += 1
        self.sources[ins.provenance.corpus if ins.provenance else None] += 1
        self.layers.update({g.vocabulary for g in ins.grounding})
        if ins.annotator:
            self.annotators.add(ins.annotator)
        self.tasks += len(ins.tasks)
        self.arguments += sum(len(t.arguments) for t in ins.tasks)
        self.modifiers += sum(len(a.modifiers) for t in ins.tasks for a in t.arguments)

    @property
    def total(self) -> int:
        return sum(self.splits.values())


@dataclass(frozen=True)
class DataFile:
    split: str
    path: str  # relative to the export folder
    sha256: str
    rows: int


# --- writing --------------------------------------------------------------------------------------------------

def export_hf_hub(corpus: Path | str, out: Path | str, *, pretty_name: str | None = None) -> ExportReport:
    """Export a canonical corpus (folder or ``.jsonl``): its manifest gives name, license, citation and
    description, the validator the known issues."""
    require_hub()
    arrow_schema()  # fail on a missing extra, or an output it must not replace, before the validator runs
    corpus = Path(corpus)
    check_replaceable(out, FORMAT, [corpus])
    manifest = load_manifest_or_none(corpus) or Manifest(name=corpus.stem)
    issues, summary = validator_issues(corpus)
    return write_hf_hub(iter_instructions(corpus), out, manifest=manifest, issues=issues, summary=summary,
                        pretty_name=pretty_name, inputs=[corpus])


def write_hf_hub(instructions: Iterable[Instruction], out: Path | str, *, manifest: Manifest,
                 issues: Sequence[Issue] = (), summary: ValidationSummary | None = None,
                 pretty_name: str | None = None, inputs: Iterable[Path | str] = ()) -> ExportReport:
    """Write the hub folder for these instructions, described by ``manifest`` (its files are not used);
    ``inputs`` go to the output guard. An export of no instructions is refused."""
    pa, pq = require_hub()
    schema = arrow_schema()
    report, profile = ExportReport(), Profile()
    with export_folder(out, FORMAT, report, inputs=inputs) as tmp:
        (tmp / DATA).mkdir()
        writers: dict[str, object] = {}
        pending: dict[str, list[dict]] = {}

        def flush(key: str) -> None:
            if key not in writers:
                writers[key] = pq.ParquetWriter(tmp / _data_path(key), schema)
            writers[key].write_table(pa.Table.from_pylist(pending.pop(key), schema=schema))

        try:
            for ins in instructions:
                key = dataset_split_name(ins.split)
                pending.setdefault(key, []).append(row_of(ins))
                profile.add(key, ins)
                if len(pending[key]) >= _BATCH:
                    flush(key)
            for key in list(pending):
                flush(key)
        finally:
            for w in writers.values():
                w.close()
        if not profile.total:
            raise InputError("nothing to export: the corpus holds no instructions",
                             fix="export a corpus with at least one instruction")
        files = [DataFile(key, _data_path(key), sha256_file(tmp / _data_path(key)), n)
                 for key, n in profile.splits.items()]
        report.written.update(profile.splits)
        meta = {"name": manifest.name, "pretty_name": pretty_name or manifest.name, **_corpus_fields(manifest)}
        (tmp / CROISSANT).write_text(json.dumps(croissant(meta, files, schema), indent=2, ensure_ascii=False) + "\n",
                                     encoding="utf-8")
        (tmp / CARD).write_text(dataset_card(meta, files, profile, issues, summary, manifest), encoding="utf-8")
        write_info(tmp, FORMAT, report, DROPS, corpus=_corpus_fields(manifest),
                   data_files={f.split: {"path": f.path, "sha256": f.sha256} for f in files})
    return report


def _data_path(split: str) -> str:
    return f"{DATA}/{split}.parquet"


def _corpus_fields(manifest: Manifest) -> dict:
    return {k: getattr(manifest, k) for k in CORPUS_FIELDS}


def hub_license(license: str | None) -> str:
    """The hub's license id: lowercase SPDX (``MIT`` -> ``mit``), ``unknown`` when the manifest names none."""
    return license.strip().lower() if license and license.strip() else "unknown"


def size_category(n: int) -> str:
    return next((name for bound, name in _SIZES if n < bound), "n>100M")


# --- Croissant ------------------------------------------------------------------------------------------------

def croissant(meta: dict, files: list[DataFile], schema) -> dict:
    """Croissant 1.0 JSON-LD: each Parquet file with its sha256, and a RecordSet per split whose fields follow
    the Parquet schema (a list is ``repeated``, a struct has ``subField``s read with a jsonPath)."""
    pa, _ = require_hub()
    doc = {
        "@context": _CROISSANT_CONTEXT, "@type": "sc:Dataset", "name": meta["name"],
        "description": meta["description"] or _default_description(meta),
        "conformsTo": "http://mlcommons.org/croissant/1.0", "version": meta["version"],
        "keywords": ["robot instructions", "task and argument extraction", "grounding", "tagE"],
    }
    optional = {"license": meta["license"], "url": meta["homepage"], "citeAs": meta["citation"]}
    doc.update({k: v for k, v in optional.items() if v})
    doc["distribution"] = [{"@type": "cr:FileObject", "@id": f.path, "name": f.path, "contentUrl": f.path,
                            "encodingFormat": "application/x-parquet", "sha256": f.sha256} for f in files]
    doc["recordSet"] = [{
        "@type": "cr:RecordSet", "@id": f.split, "name": f.split,
        "description": f"the {f.rows} instructions of split {f.split}",
        "field": [_croissant_field(pa, f, [col.name], col.type, col.name) for col in schema],
    } for f in files]
    return doc


def _croissant_field(pa, file: DataFile, path: list[str], arrow_type, column: str) -> dict:
    out = {"@type": "cr:Field", "@id": "/".join([file.split, *path]), "name": path[-1]}
    if len(path) == 1 and path[0] in COLUMNS:
        out["description"] = COLUMNS[path[0]]
    extract = {"fileObject": {"@id": file.path}, "extract": {"column": column}}
    out["source"] = extract if len(path) == 1 else {**extract, "transform": {"jsonPath": path[-1]}}
    if pa.types.is_list(arrow_type) or pa.types.is_large_list(arrow_type):
        out["repeated"] = True
        arrow_type = arrow_type.value_type
    if pa.types.is_struct(arrow_type):
        out["subField"] = [_croissant_field(pa, file, [*path, f.name], f.type, column) for f in arrow_type]
    elif pa.types.is_integer(arrow_type):
        out["dataType"] = "sc:Integer"
    elif pa.types.is_string(arrow_type) or pa.types.is_large_string(arrow_type):
        out["dataType"] = "sc:Text"
    else:  # the hf-datasets layout changed: say so rather than describe a column wrongly
        raise TypeError(f"no Croissant data type for the Arrow type {arrow_type} of {'/'.join(path)}")
    return out


def _default_description(meta: dict) -> str:
    return f"{meta['name']}: robot instructions annotated in the tagE scheme (tasks, arguments, grounding)."


# --- the dataset card -----------------------------------------------------------------------------------------

def yaml_block(value, indent: int = 0) -> list[str]:
    """Block-style YAML for dicts, lists and scalars; every scalar is written as JSON, which YAML reads as is."""
    pad = " " * indent
    lines: list[str] = []
    if isinstance(value, dict):
        for k, v in value.items():
            if isinstance(v, (dict, list)) and v:
                lines.append(f"{pad}{k}:")
                lines += yaml_block(v, indent + (0 if isinstance(v, list) else 2))
            else:
                lines.append(f"{pad}{k}: {json.dumps(v, ensure_ascii=False)}")
    elif isinstance(value, list):
        for item in value:
            inner = yaml_block(item, indent + 2)
            lines.append(f"{pad}- {inner[0].lstrip()}")
            lines += inner[1:]
    else:
        lines.append(f"{pad}{json.dumps(value, ensure_ascii=False)}")
    return lines


def card_header(meta: dict, files: list[DataFile], total: int) -> dict:
    header = {
        "pretty_name": meta["pretty_name"], "license": hub_license(meta["license"]),
        "task_categories": ["token-classification"],
        "tags": ["robotics", "instruction-understanding", "semantic-parsing", "grounding", "tage"],
        "size_categories": [size_category(total)],
        "configs": [{"config_name": "default", "data_files": [{"split": f.split, "path": f.path} for f in files]}],
    }
    if meta["citation"]:
        header["citation"] = meta["citation"]
    return header


def dataset_card(meta: dict, files: list[DataFile], profile: Profile, issues: Sequence[Issue],
                 summary: ValidationSummary | None, manifest: Manifest) -> str:
    md = ["---", *yaml_block(card_header(meta, files, profile.total)), "---", "",
          f"# {meta['pretty_name']}", "", meta["description"] or _default_description(meta), ""]
    md += ["| split | instructions | file | sha256 |", "| --- | ---: | --- | --- |"]
    md += [f"| {f.split} | {f.rows} | `{f.path}` | `{f.sha256}` |" for f in files]
    md += ["", "```python", "import datasets", 'dd = datasets.load_dataset("PATH-OR-HUB-ID")  '
           f"# {', '.join(f.split for f in files)}", "```", "",
           "`croissant.json` describes the same files as Croissant 1.0 metadata. "
           "`tage import hf-hub FOLDER -o CORPUS` gives back the canonical tagE corpus, losslessly.", "",
           "## Columns", "", "| column | what |", "| --- | --- |"]
    md += [f"| `{k}` | {v} |" for k, v in COLUMNS.items()]
    md += ["", "Spans are `{start, end}` over `tokens`, 0-based and inclusive; a task's `arguments` are "
           "`{start, end, type, modifiers}`, a modifier `{start, end, type}`.", ""]
    md += ["## Datasheet", "", "### Source", ""]
    md += [f"- {_count(n, 'instruction')} from {f'`{src}`' if src else 'no recorded source'}"
           for src, n in profile.sources.most_common()]
    md += [f"- homepage: {meta['homepage']}" if meta["homepage"] else "- homepage: none recorded",
           f"- corpus version {meta['version']}, written by {manifest.created_by}; exported by tage {__version__}", ""]
    md += ["### Annotation", "",
           "Each instruction is annotated in the tagE scheme (Sarkar et al., Findings of EMNLP 2023): a sequence of "
           "tasks, each a token span with a task type and its own arguments (span and argument type, with optional "
           "modifiers), and, kept apart, grounding layers that tag argument words with an object detector's "
           "classes (BIO).", "",
           f"- {_count(profile.tasks, 'task')}, {_count(profile.arguments, 'argument')}, "
           f"{_count(profile.modifiers, 'modifier')}",
           "- status: " + ", ".join(f"{s} {n}" for s, n in profile.statuses.most_common()),
           "- grounding layers: " + (", ".join(f"`{v}` ({n} instructions)" for v, n in sorted(profile.layers.items()))
                                     or "none"),
           f"- annotators: {len(profile.annotators)} named" if profile.annotators else "- annotators: none recorded"]
    if manifest.inventories:
        md.append("- type inventories (sha256): "
                  + ", ".join(f"`{k}` {v[:12]}" for k, v in manifest.inventories.items()))
    md += ["", "### Known issues", ""]
    if summary is None:
        md.append("The validator was not run on this export.")
    elif not issues:
        md.append(f"`tage validate` (tage {__version__}) reports no finding.")
    else:
        md += [f"`tage validate` (tage {__version__}) reports {_count(summary.errors, 'error')} and "
               f"{_count(summary.warnings, 'warning')}:", "",
               "| code | severity | what | count | first in |", "| --- | --- | --- | ---: | --- |"]
        md += [f"| {i.code} | {i.severity} | {i.what} | {i.count} | `{i.first}` |" for i in issues]
    md += ["", "### License", "", meta["license"] or "No license is recorded in the corpus manifest.", "",
           "## Citation", ""]
    md += ["```", meta["citation"], "```"] if meta["citation"] else ["No citation is recorded in the corpus manifest."]
    return "\n".join(md) + "\n"


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


# --- reading back ---------------------------------------------------------------------------------------------

def hub_corpus_fields(folder: Path | str) -> dict:
    """The corpus metadata (name, version, description, license, citation, homepage) an export recorded, as
    keyword arguments of :func:`corpus.write_corpus`."""
    recorded = read_info(Path(folder), FORMAT).get("corpus")
    fields = {k: recorded[k] for k in CORPUS_FIELDS if k in recorded} if isinstance(recorded, dict) else {}
    try:
        Manifest(**{"name": "?", **fields})
    except ValidationError as e:
        raise InputError(f"the corpus metadata in export.json is not a manifest's: {e.errors()[0]['msg']}",
                         file=str(Path(folder) / INFO), fix="export the corpus again") from None
    return fields


def read_hf_hub(folder: Path | str) -> Iterator[Instruction]:
    """The instructions of a hub export folder, split by split; each Parquet file is checked against the sha256
    recorded when it was written."""
    _, pq = require_hub("tage import hf-hub")
    folder = Path(folder)
    info = read_info(folder, FORMAT)
    for split, entry in (info.get("data_files") or {}).items():
        if not (isinstance(entry, dict) and isinstance(entry.get("path"), str) and "sha256" in entry):
            raise InputError(f"split {split!r} has no file and sha256 in export.json", file=str(folder / INFO),
                             fix="export the corpus again")
        path = folder / entry["path"]
        if not path.is_file():
            raise InputError(f"split {split!r}: its file {entry['path']} is missing", file=str(folder),
                             fix="download the whole folder, or export it again")
        if sha256_file(path) != entry["sha256"]:
            raise InputError(f"the file changed after it was exported (its sha256 is not the one in {INFO})",
                             file=str(path), fix="export the corpus again rather than editing the Parquet file")
        yield from _read_parquet(pq, path)


def _read_parquet(pq, path: Path) -> Iterator[Instruction]:
    try:
        pf = pq.ParquetFile(path)
    except Exception as e:  # pyarrow raises ArrowInvalid, OSError, ... for a file that is not Parquet
        raise InputError(f"not a Parquet file: {e}", file=str(path)) from None
    missing = [c for c in COLUMNS if c not in pf.schema_arrow.names]
    if missing:
        raise InputError(f"the Parquet file lacks the columns {', '.join(missing)}", file=str(path),
                         fix="pass a folder written by `tage export hf-hub`")
    i = 0
    for batch in pf.iter_batches(batch_size=_BATCH):
        for row in batch.to_pylist():
            try:
                yield instruction_of(row)
            except (KeyError, ValueError, TypeError) as e:
                raise InputError(f"row {i} is not a tagE instruction: {e}", file=str(path)) from None
            i += 1

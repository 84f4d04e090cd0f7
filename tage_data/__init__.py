"""tagE data: schema, inventories, codecs, validator, importers, exporters, splits, grounding, statistics.

The Python API (the README's "Python" section lists it with examples)::

    import tage_data
    corpus = tage_data.load("corpora/household/corpus")        # {split: [Instruction]}
    findings = tage_data.validate("corpus/")
    tage_data.import_release("tage-release/", "release/")      # every importer and exporter: one function

Importers, exporters, the splitter and the re-grounder are imported on first use, so ``import tage_data``
stays light (the command line starts in a fraction of a second) and needs none of the optional extras.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

from .errors import InputError, ParseError, TageError  # noqa: E402
from .model import Argument, GroundingLayer, Instruction, Modifier, Provenance, Span, Status, Task, tokenize  # noqa: E402
from .inventory import DEFAULT_VOCABULARY, load_inventory, load_vocabulary  # noqa: E402
from .codecs.spanstring import parse_span_string, scan_span_string, write_span_string  # noqa: E402
from .codecs.seq2seq import parse_seq2seq, scan_seq2seq, write_seq2seq  # noqa: E402
from .corpus import iter_instructions, iter_records, read_instructions, write_corpus, write_jsonl  # noqa: E402
from .api import iter_load, iter_load_records, load, validate  # noqa: E402
from .validator import ValidationOptions, ValidationSummary, validate_paths  # noqa: E402
from .stats import compute_stats  # noqa: E402

# name -> module that defines it; resolved by __getattr__ on first use
_LAZY = {
    # importers: a source folder or file -> a canonical corpus folder (atomic), returning a report
    "import_corpus": "converters.base", "CorpusInfo": "converters.base", "Converter": "converters.base",
    "import_release": "converters.release", "import_huric": "converters.huric", "import_alfred": "converters.alfred",
    # exporters: instructions -> a folder of another format (atomic), returning an ExportReport
    "export_release": "exports.release", "instruction_to_seq2seq": "exports.release",
    "export_seq2seq": "exports.seq2seq", "export_conll": "exports.conll", "export_docbin": "exports.docbin",
    "read_docbin": "exports.docbin", "export_hf_datasets": "exports.hf_datasets",
    "load_hf_datasets": "exports.hf_datasets", "export_hf_hub": "exports.hf_hub", "read_hf_hub": "exports.hf_hub",
    # splits, grounding, scoring
    "split_corpus": "splitting.pipeline", "SplitOptions": "splitting.pipeline", "parse_split_spec": "splitting.targets",
    "ground_corpus": "regrounding", "reground": "regrounding",
    "evaluate_files": "evaluation", "score_instructions": "scoring",
}


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'tage_data' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "Argument", "GroundingLayer", "Instruction", "Modifier", "Provenance", "Span", "Status", "Task", "tokenize",
    "TageError", "ParseError", "InputError", "DEFAULT_VOCABULARY", "load_inventory", "load_vocabulary",
    "parse_span_string", "scan_span_string", "write_span_string", "parse_seq2seq", "scan_seq2seq", "write_seq2seq",
    "iter_instructions", "iter_records", "read_instructions", "write_corpus", "write_jsonl",
    "load", "iter_load", "iter_load_records", "validate", "ValidationOptions", "ValidationSummary", "validate_paths",
    "compute_stats", *_LAZY,
]

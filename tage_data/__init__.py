"""tagE data: schema, inventories, codecs, validator, importers, converters, splits, statistics.

The plain-function API most users need::

    from tage_data import read_instructions, write_corpus, validate_paths, import_release, compute_stats
"""

__version__ = "0.1.0"

from .errors import InputError, ParseError, TageError  # noqa: E402
from .model import Argument, GroundingLayer, Instruction, Modifier, Provenance, Span, Status, Task, tokenize  # noqa: E402
from .inventory import load_inventory, load_vocabulary  # noqa: E402
from .codecs.spanstring import parse_span_string, write_span_string  # noqa: E402
from .codecs.seq2seq import parse_seq2seq, write_seq2seq  # noqa: E402
from .corpus import iter_instructions, iter_records, read_instructions, write_corpus, write_jsonl  # noqa: E402
from .validate import ValidationOptions, validate_paths  # noqa: E402
from .converters.release import import_release  # noqa: E402
from .exports.release import export_release, instruction_to_seq2seq  # noqa: E402
from .stats import compute_stats  # noqa: E402

__all__ = [
    "Argument", "GroundingLayer", "Instruction", "Modifier", "Provenance", "Span", "Status", "Task", "tokenize",
    "TageError", "ParseError", "InputError", "load_inventory", "load_vocabulary",
    "parse_span_string", "write_span_string", "parse_seq2seq", "write_seq2seq",
    "iter_instructions", "iter_records", "read_instructions", "write_corpus", "write_jsonl",
    "ValidationOptions", "validate_paths", "import_release", "export_release", "instruction_to_seq2seq",
    "compute_stats",
]

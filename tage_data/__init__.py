"""tagE data: schema, inventories, codecs, validator, importers, statistics."""

from .errors import InputError, ParseError, TageError
from .model import Argument, GroundingLayer, Instruction, Modifier, Provenance, Span, Status, Task, tokenize

__all__ = [
    "Argument", "GroundingLayer", "Instruction", "Modifier", "Provenance", "Span", "Status", "Task",
    "tokenize", "TageError", "ParseError", "InputError",
]
__version__ = "0.1.0"

"""Options and choices that several commands share, spelled once (as spaCy's CLI does with its ``Arg``/``Opt``
helpers): the same name, alias and help everywhere."""

from __future__ import annotations

from enum import Enum

import typer

from ..inventory import DEFAULT_VOCABULARY
from ..text import comma_list


def vocabulary_option(help: str = "Detector vocabulary of the grounding layer: name or name@version.") -> typer.models.OptionInfo:
    """``--vocabulary`` (``--vocab`` kept as its short alias)."""
    return typer.Option("--vocabulary", "--vocab", help=help)


def output_option(help: str = "Output folder (replaced atomically).") -> typer.models.OptionInfo:
    return typer.Option("-o", "--output", help=help)


def allow_empty_option() -> typer.models.OptionInfo:
    """``--allow-empty``: replace an earlier output that holds instructions with one that holds none."""
    return typer.Option("--allow-empty", help="Replace an earlier output that holds instructions even when the new "
                                              "one holds none (refused otherwise; see docs/safe-io.md).")


def split_names(values: list[str] | None) -> frozenset[str]:
    """Repeated options and comma-separated lists both work: ``--split train,dev --split test``."""
    return frozenset(comma_list(values))


class Precision(str, Enum):
    """Encoder precision for inference."""

    auto = "auto"
    float32 = "float32"
    bfloat16 = "bfloat16"


__all__ = ["DEFAULT_VOCABULARY", "allow_empty_option", "Precision", "output_option", "split_names", "vocabulary_option"]

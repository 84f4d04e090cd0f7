from __future__ import annotations

import json
import sys
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from ...text import comma_list
from .. import msg
from ..app import app
from ..options import vocabulary_option


class Format(str, Enum):
    """How findings are printed."""

    text = "text"  # file:line: code severity: message, then a summary table
    json = "json"  # one JSON object per finding


def _codes(value: str | None) -> frozenset[str]:
    return frozenset(c.upper() for c in comma_list(value))


@app.command()
def validate(
    paths: Annotated[list[Path] | None, typer.Argument(help="Corpus folders, .jsonl files, release CSVs or release folders.")] = None,
    format: Annotated[Format, typer.Option("--format", "-f", help="text, or json: one JSON object per finding.")] = Format.text,
    select: Annotated[str | None, typer.Option(help="Only these codes or code prefixes, comma-separated (e.g. TG1,TG508).")] = None,
    ignore: Annotated[str | None, typer.Option(help="Drop these codes or prefixes, comma-separated.")] = None,
    unusual_arguments: Annotated[bool, typer.Option(help="Also warn about argument types the paper does not list for a task type (TG205).")] = False,
    grounding_names: Annotated[bool, typer.Option(help="Also warn about grounding chunks whose words name another "
                                                  "class, sit beside their class's name or misspell it (TG407-TG409).")] = False,
    errors_only: Annotated[bool, typer.Option("--errors-only", help="Print errors, not warnings.")] = False,
    cross_checks: Annotated[bool, typer.Option("--cross/--no-cross", help="Checks across instructions (duplicates, "
                                               "conflicting annotations, test leakage); off keeps memory flat.")] = True,
    vocabulary: Annotated[list[Path] | None, vocabulary_option("A detector vocabulary file outside "
                                                               "schemas/vocabularies (repeatable).")] = None,
    list_codes: Annotated[bool, typer.Option("--list-codes", help="Print every finding code and exit.")] = False,
) -> None:
    """Check corpora strictly. Exit 0 when clean, 1 when errors were found, 2 on unusable input."""
    from ...findings import CODES
    from ...validator import ValidationOptions, ValidationSummary, validate_paths

    if list_codes:
        for code, (severity, what) in CODES.items():
            sys.stdout.write(f"{code}  {severity:<7}  {what}\n")
        raise typer.Exit(0)
    for code in _codes(select) | _codes(ignore):
        if not any(c.startswith(code) for c in CODES):
            msg.fail(f"no finding code starts with {code!r}", fix="see the code table in README.md")
    if not paths:
        msg.fail("nothing to validate", fix="give one or more corpus folders, .jsonl or .csv files")
    options = ValidationOptions(unusual_arguments=unusual_arguments, grounding_names=grounding_names,
                                select=_codes(select), ignore=_codes(ignore),
                                cross_checks=cross_checks, vocabularies=tuple(vocabulary or ()))
    summary = ValidationSummary()
    out = sys.stdout
    for f in validate_paths(paths, options, summary):
        if errors_only and f.severity != "error":
            continue
        if format is Format.json:
            out.write(json.dumps(f.as_dict(), ensure_ascii=False) + "\n")
        else:
            text = f"  [{f.text}]" if f.text else ""
            fix = f"  (fix: {f.fix})" if f.fix else ""
            out.write(f"{f.file}:{f.line}: {f.code} {f.severity}: {f.message}{text}{fix}\n")
    if format is Format.text:
        _print_summary(summary, CODES)
    raise typer.Exit(1 if summary.errors else 0)


def _print_summary(summary, codes) -> None:
    from rich.table import Table

    if summary.by_code:
        table = Table(title="findings by code", title_justify="left")
        for col in ("code", "severity", "what", "count"):
            table.add_column(col, justify="right" if col == "count" else "left")
        for code, n in sorted(summary.by_code.items()):
            table.add_row(code, codes[code][0], codes[code][1], str(n))
        msg.err_console.print(table)
    line = (f"{summary.instructions} instructions in {summary.files} files: "
            f"{summary.errors} errors, {summary.warnings} warnings")
    (msg.error if summary.errors else msg.good)(line)

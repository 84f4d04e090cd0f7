from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .. import msg
from ..app import app


@app.command()
def schema(
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Folder (default schemas/jsonschema).")] = None,
    check: Annotated[bool, typer.Option("--check", help="Only report whether the exported schemas are stale (exit 1).")] = False,
) -> None:
    """Export the JSON Schemas of the canonical format (instruction, manifest)."""
    from ...jsonschema import export_schemas, stale_schemas

    if check:
        stale = stale_schemas(output)
        if stale:
            msg.error(f"stale: {', '.join(stale)} — run `tage schema`")
            raise typer.Exit(1)
        msg.good("JSON Schemas are up to date")
        return
    for p in export_schemas(output):
        msg.good(f"wrote {p}")

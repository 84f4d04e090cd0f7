from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .. import msg
from ..app import corpus_app


@corpus_app.command("list")
def corpus_list() -> None:
    """The corpora with recipes: name, license, files, upstream."""
    from rich.table import Table

    from ...recipes import load_recipe, recipe_paths

    t = Table()
    for col in ("name", "license", "files", "upstream", "import with"):
        t.add_column(col)
    for p in recipe_paths():
        r = load_recipe(p.stem)
        t.add_row(r.name, r.license, str(len(r.files)), r.upstream, r.importer)
    msg.console.print(t)


@corpus_app.command("fetch")
def corpus_fetch(
    name: Annotated[str, typer.Argument(help="Recipe name (see `tage corpus list`).")],
    source: Annotated[Path | None, typer.Option("--from", help="Copy from this local folder instead of downloading.")] = None,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="Destination (default $TAGE_DATA/NAME or ~/.cache/tage/corpora/NAME).")] = None,
) -> None:
    """Download (or copy with --from) a public corpus; every file's sha256 is verified before anything is written."""
    from ...recipes import default_destination, fetch, load_recipe

    recipe = load_recipe(name)
    dest = output or default_destination(name)
    n = fetch(recipe, dest, source)
    msg.good(f"{n} files of {name} verified and written to {dest}")
    msg.info(f"license {recipe.license}; cite: {recipe.citation}")
    if recipe.importer:
        msg.info(f"next: {recipe.importer} {dest} -o <corpus folder>")


@corpus_app.command("verify")
def corpus_verify(
    name: Annotated[str, typer.Argument(help="Recipe name.")],
    folder: Annotated[Path, typer.Argument(help="Folder holding the corpus files.")],
) -> None:
    """Check a local copy against the recipe's sha256 checksums (exit 1 when any differs or is missing)."""
    from ...recipes import load_recipe, verify

    if not folder.is_dir():
        msg.fail("not a folder", where=str(folder))
    r = verify(load_recipe(name), folder)
    for p in r.missing:
        msg.error(f"missing: {p}")
    for p in r.mismatched:
        msg.error(f"sha256 differs: {p}")
    if not r.clean:
        raise typer.Exit(1)
    msg.good(f"all {len(r.ok)} files of {name} match the recipe")

"""The ``tage`` Typer app and its sub-apps. Command modules in ``tage_data.cli.commands`` attach to these."""

from __future__ import annotations

import typer

app = typer.Typer(
    name="tage",
    help="tagE toolkit: validate, convert, annotate, split and model grounded robot-instruction corpora.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode="rich",
)
import_app = typer.Typer(help="Convert a public corpus into the canonical tagE format.", no_args_is_help=True)
export_app = typer.Typer(help="Write a canonical corpus in another format.", no_args_is_help=True)
corpus_app = typer.Typer(help="Fetch and verify public corpora from their recipes in corpora/.", no_args_is_help=True)

app.add_typer(import_app, name="import")
app.add_typer(export_app, name="export")
app.add_typer(corpus_app, name="corpus")

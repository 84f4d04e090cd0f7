"""The one place the CLI talks to the user (in the spirit of spaCy's wasabi ``msg``)."""

from __future__ import annotations

import sys
from typing import NoReturn

from rich.console import Console

console = Console(highlight=False)
err_console = Console(stderr=True, highlight=False, soft_wrap=True)


def info(text: str) -> None:
    err_console.print(f"[cyan]ℹ[/] {text}")


def good(text: str) -> None:
    err_console.print(f"[green]✔[/] {text}")


def warn(text: str) -> None:
    err_console.print(f"[yellow]⚠[/] {text}")


def error(text: str) -> None:
    """An error line that does not end the program (e.g. a validator summary)."""
    err_console.print(f"[red]✘[/] {text}")


def fail(text: str, *, where: str | None = None, fix: str | None = None, exit_code: int = 2) -> NoReturn:
    """Print one clear error (what, where, how to fix) and exit; 2 means unusable input or options."""
    head = f"{where}: {text}" if where else text
    err_console.print(f"[red]✘[/] {head}", markup=True)
    if fix:
        err_console.print(f"  [dim]fix:[/] {fix}")
    sys.exit(exit_code)

"""The one place the CLI talks to the user (in the spirit of spaCy's wasabi ``msg``). Messages are plain text:
they are escaped, so ``tage[nlp]`` or a file name with brackets prints as written."""

from __future__ import annotations

import sys
from typing import NoReturn

from rich.console import Console
from rich.markup import escape

console = Console(highlight=False)
err_console = Console(stderr=True, highlight=False, soft_wrap=True)


def info(text: str) -> None:
    err_console.print(f"[cyan]ℹ[/] {escape(text)}")


def good(text: str) -> None:
    err_console.print(f"[green]✔[/] {escape(text)}")


def warn(text: str) -> None:
    err_console.print(f"[yellow]⚠[/] {escape(text)}")


def error(text: str) -> None:
    """An error line that does not end the program (e.g. a validator summary)."""
    err_console.print(f"[red]✘[/] {escape(text)}")


def fail(text: str, *, where: str | None = None, fix: str | None = None, exit_code: int = 2) -> NoReturn:
    """Print one clear error (what, where, how to fix) and exit; 2 means unusable input or options."""
    head = f"{where}: {text}" if where else text
    err_console.print(f"[red]✘[/] {escape(head)}")
    if fix:
        err_console.print(f"  [dim]fix:[/] {escape(fix)}")
    sys.exit(exit_code)

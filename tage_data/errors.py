"""Exceptions a user can cause. The CLI turns each into one clear message and exit code 2."""

from __future__ import annotations


class TageError(Exception):
    """Base of all errors caused by input or options: what is wrong, where, and how to fix it."""

    def __init__(self, message: str, *, where: str | None = None, fix: str | None = None):
        super().__init__(message)
        self.message = message
        self.where = where
        self.fix = fix

    def __str__(self) -> str:
        parts = [f"{self.where}: {self.message}" if self.where else self.message]
        if self.fix:
            parts.append(f"fix: {self.fix}")
        return " — ".join(parts)


class ParseError(TageError):
    """A string in one of the tagE notations could not be read.

    ``position`` is the 0-based character offset in ``text`` where reading failed.
    """

    def __init__(self, message: str, text: str, position: int, *, fix: str | None = None):
        super().__init__(message, where=f"column {position + 1}", fix=fix)
        self.text = text
        self.position = position

    def pointer(self) -> str:
        """The offending text with a caret under the failing position."""
        return f"{self.text}\n{' ' * self.position}^"


class InputError(TageError):
    """A file could not be used (missing, unreadable, wrong format). Carries file and 1-based line."""

    def __init__(self, message: str, *, file: str | None = None, line: int | None = None, fix: str | None = None):
        where = None
        if file is not None:
            where = f"{file}:{line}" if line is not None else str(file)
        super().__init__(message, where=where, fix=fix)
        self.file = file
        self.line = line

"""The summary every export command prints (not a command module: it registers nothing)."""

from __future__ import annotations

from pathlib import Path

from .. import msg


def report_export(report, output: Path, suffix: str) -> None:
    files = ", ".join(f"{name}{suffix} ({n})" for name, n in report.written.items()) or "no files"
    msg.good(f"wrote {report.total} instructions to {output}: {files}")
    if report.skipped:
        shown = "; ".join(f"{ident}: {why}" for ident, why in report.skipped[:5])
        more = f" (and {len(report.skipped) - 5} more)" if len(report.skipped) > 5 else ""
        msg.warn(f"skipped {len(report.skipped)} instructions — {shown}{more}")

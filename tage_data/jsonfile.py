"""Reading a JSON file a user or the package gave us: one place that turns every way it can fail into an
:class:`~tage_data.errors.InputError` with the file, the line and a fix."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .errors import InputError


def load_json(path: Path | str, *, what: str = "file", fix: str | None = None) -> Any:
    """The parsed content of ``path``. ``what`` names it in messages ("inventory file", "mapping file");
    ``fix`` is offered when the file is missing."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{what} not found", file=str(path), fix=fix) from None
    except UnicodeDecodeError as e:
        raise InputError(f"{what} is not UTF-8 (byte {e.start})", file=str(path),
                         fix="save the file as UTF-8") from None
    except OSError as e:
        raise InputError(f"cannot read the {what}: {e.strerror or e}", file=str(path)) from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(f"invalid JSON: {e.msg} (column {e.colno})", file=str(path), line=e.lineno) from None
    except RecursionError:
        raise InputError("invalid JSON: nested too deeply", file=str(path)) from None

"""JSON Schemas of the canonical format, exported into ``schemas/jsonschema/`` (a test keeps them fresh)."""

from __future__ import annotations

import json
from pathlib import Path

from .atomic import atomic_write
from .corpus import Manifest
from .resources import schemas_dir
from .model import Instruction

MODELS = {"instruction": Instruction, "manifest": Manifest}


def render_schemas() -> dict[str, str]:
    """File name -> JSON text of every exported schema."""
    out = {}
    for name, model in MODELS.items():
        schema = model.model_json_schema()
        schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
        schema["$id"] = f"https://tage.dev/schemas/{name}.schema.json"
        out[f"{name}.schema.json"] = json.dumps(schema, indent=2, sort_keys=True) + "\n"
    return out


def export_schemas(folder: Path | None = None) -> list[Path]:
    folder = folder or schemas_dir() / "jsonschema"
    written = []
    for name, text in render_schemas().items():
        with atomic_write(folder / name) as f:
            f.write(text)
        written.append(folder / name)
    return written


def stale_schemas(folder: Path | None = None) -> list[str]:
    folder = folder or schemas_dir() / "jsonschema"
    return [n for n, text in render_schemas().items()
            if not (folder / n).exists() or (folder / n).read_text(encoding="utf-8") != text]
